//! Feasible fraction of each sampler's candidates per skill, on synthetic cuboid clouds.
//!
//! `cargo run -p sampler --example feasibility -- [OBJECTS] [CANDIDATES_PER_OBJECT] [SEED]`

use planner::collision::Environment;
use planner::robot::{Joints, RobotModel};
use planner::skills::{MotionPlanner, SkillOptions};
use sampler::quality::measure_feasibility;
use sampler::{Sampler, SamplerKind, SamplerOptions};
use shared_types::config::Config;
use shared_types::messages::SkillKind;

fn main() -> anyhow::Result<()> {
    let args: Vec<u64> = std::env::args()
        .skip(1)
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    let objects = args.first().copied().unwrap_or(10) as usize;
    let per_object = args.get(1).copied().unwrap_or(16) as usize;
    let seed = args.get(2).copied().unwrap_or(1);
    let config = Config::default_config();
    let model = RobotModel::from_urdf(&config.robot_urdf()?)?;
    let t = &config.table;
    let planner = MotionPlanner::new(
        model.clone(),
        Environment::with_table(t.center_xy_m, t.size_xy_m, t.thickness_m),
        (
            Joints::from_column_slice(&config.robot.home_right),
            Joints::from_column_slice(&config.robot.home_left),
        ),
        SkillOptions::default(),
    );
    println!("{objects} cuboids x {per_object} candidates per skill and kind, seed {seed}");
    println!(
        "{:<10} {:<10} {:>9} {:>9}  failures",
        "kind", "skill", "returned", "feasible"
    );
    for kind in SamplerKind::ALL {
        let sampler = Sampler::new(kind, &model, SamplerOptions::from_config(&config.sampler))?;
        for skill in SkillKind::ALL {
            let r = measure_feasibility(&sampler, &planner, skill, objects, per_object, seed);
            let fails: Vec<String> = r.failures.iter().map(|(k, v)| format!("{k}:{v}")).collect();
            println!(
                "{:<10} {:<10} {:>9} {:>8.1}%  {}",
                kind.name(),
                skill.name(),
                r.returned,
                100.0 * r.fraction(),
                fails.join(" ")
            );
        }
    }
    Ok(())
}
