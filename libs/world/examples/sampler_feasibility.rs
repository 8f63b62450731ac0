//! Feasible fraction of each sampler's candidates per skill, on clouds the cameras render of
//! cuboids (edges 3–15 cm) in each skill's start region, grasp masks registered to subgoals as
//! the planner does; prints the first failed check of the others (for grasps with the phase
//! and the colliding pair).
//!
//! `cargo run --release -p world --example sampler_feasibility -- [OBJECTS] [CANDIDATES_PER_OBJECT]
//! [SEED] [--synthetic] [--details]`
//!
//! Rows: every skill from its start region; `grasp*` grasps at any yaw (after a pull);
//! `grasp_last` grasps on a last step (the transformation to go given, palms only).

use camera::serve::render_frame;
use camera::{CameraRig, SceneView};
use nalgebra::Isometry3;
use planner::skills::MotionPlanner;
use robot::RobotModel;
use sampler::{SamplerContext, new_sampler};
use shared_types::ObjectShape;
use shared_types::config::Config;
use shared_types::messages::SamplerKind;
use shared_types::messages::{Point3f, SkillKind};
use world::sampler_quality::{Measurement, StartRegion};

fn main() -> anyhow::Result<()> {
    let flags: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a.starts_with("--"))
        .collect();
    let args: Vec<u64> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    let synthetic = flags.iter().any(|f| f == "--synthetic");
    let details = flags.iter().any(|f| f == "--details");
    let objects = args.first().copied().unwrap_or(10) as usize;
    let per_object = args.get(1).copied().unwrap_or(16) as usize;
    let seed = args.get(2).copied().unwrap_or(1);
    let config = Config::default_config();
    let model = RobotModel::from_urdf(&config.robot_urdf()?)?;
    let planner = MotionPlanner::with_model(model.clone(), &config);
    let mut measurement = Measurement::new(&planner, config.registration.clone());
    if !synthetic {
        let rig = CameraRig::new(&config.camera)?;
        let config = config.clone();
        measurement.clouds = Box::new(move |dims: &[f64; 3], pose: &Isometry3<f64>, seed| {
            let view = SceneView::new(ObjectShape::Cuboid { dims: *dims }, *pose, vec![]);
            let frame: Vec<Point3f> = render_frame(&rig, &view, seed, &config).sampled;
            frame
        });
    }
    println!(
        "{objects} cuboids x {per_object} candidates per skill and kind, seed {seed}, {} clouds",
        if synthetic { "synthetic" } else { "rendered" }
    );
    println!(
        "{:<10} {:<11} {:>9} {:>9}  failures",
        "kind", "skill", "returned", "feasible"
    );
    let mut rows: Vec<(&str, SkillKind, StartRegion, bool)> = SkillKind::ALL
        .into_iter()
        .map(|s| (s.name(), s, config.regions.start(s), false))
        .collect();
    rows.push(("grasp*", SkillKind::Grasp, config.regions.grasp(), false));
    rows.push((
        "grasp_last",
        SkillKind::Grasp,
        config.regions.start(SkillKind::Grasp),
        true,
    ));
    let context = SamplerContext::of(&config);
    for kind in SamplerKind::ALL {
        let sampler = match new_sampler(kind, &model, &config.sampler, context) {
            Ok(s) => s,
            Err(e) if kind == SamplerKind::Learned => {
                println!("{:<10} skipped: {e}", kind.name());
                continue;
            }
            Err(e) => return Err(e.into()),
        };
        for (name, skill, region, last) in &rows {
            let r = measurement.run(
                sampler.as_ref(),
                *skill,
                region,
                objects,
                per_object,
                *last,
                seed,
            );
            let fails: Vec<String> = r.failures.iter().map(|(k, v)| format!("{k}:{v}")).collect();
            println!(
                "{:<10} {:<11} {:>9} {:>8.1}%  {}",
                kind.name(),
                name,
                r.returned,
                100.0 * r.fraction(),
                fails.join(" ")
            );
            if details && *skill == SkillKind::Grasp {
                let mut d: Vec<(&String, &usize)> = r.details.iter().collect();
                d.sort_by(|a, b| b.1.cmp(a.1));
                for (k, v) in d {
                    println!("{:>24} {v:>4}  {k}", "");
                }
            }
        }
    }
    Ok(())
}
