//! Data generation timings: one start state (settle, candidates planned and executed, capture
//! of accepted ones) per skill, default config, fixed seed.
//! The throughput table of whole runs comes from `rpo datagen` (see the README).

use criterion::{Criterion, criterion_group, criterion_main};
use dataset::Split;
use shared_types::config::Config;
use shared_types::messages::SkillKind;
use world::{World, WorldOptions};

fn episodes(c: &mut Criterion) {
    let config = Config::default_config();
    let mut group = c.benchmark_group("datagen_start_state");
    group.sample_size(10);
    for skill in SkillKind::ALL {
        let world = World::new(&config, skill, Split::Train, WorldOptions::default())
            .expect("default config builds a generator");
        let mut i = 0u64;
        group.bench_function(skill.name(), |b| {
            b.iter(|| {
                i += 1;
                world.episode(0, i)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, episodes);
criterion_main!(benches);
