//! Where skill planning time goes: draws start states and parameters like `rpo datagen` (no
//! physics; the placed pose stands in for the settled one) and tallies wall time per verdict.
//! `cargo run --release -p world --example plan_profile -- [SKILL] [CANDIDATES]`

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use dataset::Split;
use planner::skills::{Infeasible, MotionPlanner, ObjectGeometry};
use robot::RobotModel;
use shared_types::config::Config;
use shared_types::messages::SkillKind;
use world::episode_rng;
use world::privileged::{PrivilegedOptions, PrivilegedSampler};
use world::start_state::StartState;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let skill = SkillKind::from_name(args.get(1).map_or("grasp", String::as_str)).expect("skill");
    let n: usize = args.get(2).map_or(2000, |s| s.parse().expect("count"));
    let config = Config::default_config();
    let model = RobotModel::from_urdf(&config.robot_urdf().unwrap()).unwrap();
    let sampler = PrivilegedSampler::new(&model, PrivilegedOptions::default()).unwrap();
    let mut region = config.regions.start(skill);
    if skill == SkillKind::Grasp {
        let grasp = config.regions.grasp();
        region = region.within(grasp.x_m, grasp.y_m).unwrap();
    }
    let mp = MotionPlanner::with_model(model, &config);
    let mut tally: BTreeMap<String, (usize, Duration)> = BTreeMap::new();
    let mut at: BTreeMap<String, usize> = BTreeMap::new();
    let mut done = 0;
    let mut id = 0u64;
    while done < n {
        id += 1;
        let mut rng = episode_rng(0, id);
        let Some(start) = StartState::sample(&region, Split::Train, &config.object, &mut rng)
        else {
            continue;
        };
        let Some(object) = ObjectGeometry::from_shape(&start.shape, start.pose) else {
            continue;
        };
        for _ in 0..4 {
            let Ok(params) = sampler.sample(skill, &start.shape, &start.pose, &mut rng) else {
                continue;
            };
            done += 1;
            let clock = Instant::now();
            let verdict = mp.plan(&params, &object, None, 0);
            let dt = clock.elapsed();
            let key = match &verdict {
                Ok(_) => "feasible".to_string(),
                Err(e) => e.code().to_string(),
            };
            let wp = match &verdict {
                Err(Infeasible::Ik { waypoint, .. })
                | Err(Infeasible::JointLimit { waypoint, .. })
                | Err(Infeasible::JointJump { waypoint, .. })
                | Err(Infeasible::Singularity { waypoint, .. })
                | Err(Infeasible::Collision { waypoint, .. }) => Some(*waypoint),
                _ => None,
            };
            if let Some(w) = wp {
                let bucket = match w {
                    0 => "0".to_string(),
                    1..=9 => "1-9".into(),
                    10..=29 => "10-29".into(),
                    30..=59 => "30-59".into(),
                    _ => "60+".into(),
                };
                *at.entry(format!("{key} @ {bucket}")).or_default() += 1;
            }
            let e = tally.entry(key).or_default();
            e.0 += 1;
            e.1 += dt;
        }
    }
    let total: Duration = tally.values().map(|v| v.1).sum();
    println!(
        "{n} {} candidates, {:.1} ms planning in all",
        skill.name(),
        total.as_secs_f64() * 1e3
    );
    println!("| verdict | count | mean ms | share of time |");
    for (k, (c, d)) in &tally {
        println!(
            "| {k} | {c} | {:.2} | {:.1} % |",
            d.as_secs_f64() * 1e3 / *c as f64,
            100.0 * d.as_secs_f64() / total.as_secs_f64()
        );
    }
    for (k, c) in &at {
        println!("{k}: {c}");
    }
}
