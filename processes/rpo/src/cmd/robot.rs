//! `rpo robot`: forward and inverse kinematics of the robot model.

use anyhow::Result;
use clap::Subcommand;
use rpo::input;
use serde_json::json;
use shared_types::Pose7;

/// Robot kinematics.
#[derive(Subcommand)]
pub enum RobotCommand {
    /// Forward kinematics: the palm tip pose for 7 joint values (URDF chain order j1 j2 j7 j3 j4 j5 j6).
    Fk {
        /// Which arm.
        #[arg(long, value_parser = ["right", "left"])]
        arm: String,
        /// Seven joint values (rad).
        #[arg(long, num_args = 1.., allow_negative_numbers = true, required = true)]
        joints: Vec<f64>,
    },
    /// Inverse kinematics: joints that put the palm tip at a pose.
    Ik {
        /// Which arm.
        #[arg(long, value_parser = ["right", "left"])]
        arm: String,
        /// Target palm tip pose, e.g. '{"pos":[0.4,-0.15,0.1],"quat_xyzw":[0,0,0,1]}'.
        #[arg(long, value_name = "JSON")]
        pose_json: String,
        /// Seed configuration (7 values); default: the arm's home.
        #[arg(long, num_args = 1.., allow_negative_numbers = true)]
        seed_joints: Option<Vec<f64>>,
        /// Seed of the random restarts.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
}

/// Runs a robot command.
pub fn run(cmd: RobotCommand, config: &shared_types::config::Config) -> Result<()> {
    use rand::SeedableRng;
    use robot::{Arm, IkOptions, IkSolver, RobotModel, joints_from_slice};
    let urdf = config.robot_urdf().map_err(|e| input(e.to_string()))?;
    let model = RobotModel::from_urdf(&urdf).map_err(|e| input(e.to_string()))?;
    let arm_of = |name: &str| {
        Arm::from_name(name)
            .ok_or_else(|| input(format!("--arm must be right or left, got {name}")))
    };
    match cmd {
        RobotCommand::Fk { arm, joints } => {
            let arm = arm_of(&arm)?;
            let q = joints_from_slice(&joints).map_err(|e| input(format!("--joints: {e}")))?;
            let chain = model.arm(arm);
            // Hardening 2, finding 6: far-out angles (1e308) gave a pose of zeros.
            if let Some(k) = chain.limit_violation(&q) {
                return Err(input(format!(
                    "--joints: joint {} ({}) is {} rad, outside its limits [{}, {}]",
                    k + 1,
                    arm.joint_name(k),
                    q[k],
                    chain.lower()[k],
                    chain.upper()[k]
                )));
            }
            let pose = Pose7::from_isometry(&chain.fk(&q));
            println!("{}", json!({"pos": pose.pos, "quat_xyzw": pose.quat_xyzw}));
        }
        RobotCommand::Ik {
            arm,
            pose_json,
            seed_joints,
            seed,
        } => {
            let arm = arm_of(&arm)?;
            let pose: Pose7 =
                serde_json::from_str(&pose_json).map_err(|e| input(format!("--pose-json: {e}")))?;
            pose.validate("--pose-json")
                .map_err(|e| input(e.to_string()))?;
            let home = match arm {
                Arm::Right => config.robot.home_right,
                Arm::Left => config.robot.home_left,
            };
            let seed_q = joints_from_slice(seed_joints.as_deref().unwrap_or(&home))
                .map_err(|e| input(format!("--seed-joints: {e}")))?;
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let chain = model.arm(arm);
            let solution = IkSolver::new(chain, IkOptions::default())
                .solve(&pose.to_isometry(), &seed_q, None, &mut rng)
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            println!(
                "{}",
                json!({
                    "joints": solution.q.as_slice(),
                    "pos_error_m": solution.pos_err_m,
                    "rot_error_rad": solution.rot_err_rad,
                    "attempts": solution.attempts,
                    "min_singular_value": chain.min_singular_value(&solution.q),
                })
            );
        }
    }
    Ok(())
}
