//! Candidates per second of each baseline sampler and skill (16 per job, 100-point cuboid
//! cloud); the learned sampler needs a trained model: `rpo bench samplers --kind learned`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use robot::RobotModel;
use sampler::synthetic::{cuboid_cloud, resting_pose};
use sampler::{SampleJob, SamplerContext, new_sampler};
use shared_types::config::Config;
use shared_types::messages::SamplerKind;
use shared_types::messages::SkillKind;

const PER_JOB: usize = 16;

fn bench_sampling(c: &mut Criterion) {
    let model = RobotModel::bundled().expect("bundled robot model");
    let config = Config::default_config();
    let dims = [0.08, 0.1, 0.09];
    let cloud = cuboid_cloud(&dims, &resting_pose(&dims, 0.4, -0.02, 0.3), 100, 0.001, 1);
    let mut group = c.benchmark_group("sample");
    group.throughput(Throughput::Elements(PER_JOB as u64));
    for kind in SamplerKind::BASELINES {
        let sampler = new_sampler(kind, &model, &config.sampler, SamplerContext::of(&config))
            .expect("palm boxes");
        for skill in SkillKind::ALL {
            let mut seed = 0u64;
            group.bench_function(format!("{}/{}", kind.name(), skill.name()), |b| {
                b.iter(|| {
                    seed += 1;
                    sampler.sample(&SampleJob {
                        skill,
                        cloud: &cloud,
                        n_candidates: PER_JOB,
                        transform_to_go: None,
                        seed,
                    })
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench_sampling);
criterion_main!(benches);
