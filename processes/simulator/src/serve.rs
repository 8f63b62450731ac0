//! The simulator's event loop: serves reset and execute requests and publishes the scene after
//! each. Generic over the iceoryx2 service kind so tests can run it in-process.

use iceoryx2::node::Node;
use iceoryx2::prelude::*;
use shared_types::Pose7;
use shared_types::config::Config;
use shared_types::ipc::{Inbox, IpcError, Outbox};
use shared_types::messages::{
    ContactSample, ExecuteHeader, ExecuteResultHeader, FixedText, JointWaypoint, MeshWord,
    MsgHeader, ResetRequest, ResetResult, SceneState, Status,
};
use shared_types::services::ServiceNames;
use thiserror::Error;

use crate::SimWorld;

/// Failures of the event loop itself (bad requests are answered, not raised).
#[derive(Debug, Error)]
pub enum ServeError {
    /// Transport failure.
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

/// The simulator's ports.
pub struct SimulatorPorts<S: Service> {
    reset_rx: Inbox<S, [MeshWord], ResetRequest>,
    reset_tx: Outbox<S, ResetResult, ()>,
    exec_rx: Inbox<S, [JointWaypoint], ExecuteHeader>,
    exec_tx: Outbox<S, [ContactSample], ExecuteResultHeader>,
    scene_tx: Outbox<S, [MeshWord], SceneState>,
}

impl<S: Service> SimulatorPorts<S> {
    /// Opens every port under the configured prefix.
    pub fn open(node: &Node<S>, config: &Config) -> Result<Self, IpcError> {
        let names = ServiceNames::new(&config.ipc.service_prefix);
        let limits = config.port_limits();
        Ok(SimulatorPorts {
            scene_tx: Outbox::slice(node, &names.scene(), &limits, 1)?,
            reset_tx: Outbox::fixed(node, &names.reset_result(), &limits)?,
            exec_tx: Outbox::slice(node, &names.execute_result(), &limits, 1024)?,
            reset_rx: Inbox::slice(node, &names.reset_request(), &limits)?,
            exec_rx: Inbox::slice(node, &names.execute_request(), &limits)?,
        })
    }
}

/// Serves requests until the process is asked to stop (SIGINT / SIGTERM).
pub fn run<S: Service>(ports: &SimulatorPorts<S>, world: &mut SimWorld) -> Result<(), ServeError>
where
    iceoryx2::port::listener::Listener<S>: SynchronousMultiplexing,
{
    // The id of the current scene: the trace id of the reset that made it (none yet).
    let mut scene = None;
    shared_types::ipc::event_loop(&[&ports.reset_rx.listener, &ports.exec_rx.listener], || {
        serve_pending(ports, world, &mut scene)
    })
}

fn serve_pending<S: Service>(
    ports: &SimulatorPorts<S>,
    world: &mut SimWorld,
    scene: &mut Option<u64>,
) -> Result<(), ServeError> {
    while let Some(sample) = ports.reset_rx.try_receive()? {
        let request = *sample.user_header();
        let span = tracing::debug_span!("reset", trace_id = request.header.trace_id);
        let _enter = span.enter();
        let reply = handle_reset(world, scene, &request, sample.payload());
        drop(sample);
        ports.reset_tx.send(reply)?;
        if reply.status == Status::Ok as u32 {
            publish_scene(ports, world, &request.header)?;
        }
    }
    while let Some(sample) = ports.exec_rx.try_receive()? {
        let header = *sample.user_header();
        let span = tracing::debug_span!("execute", trace_id = header.header.trace_id);
        let _enter = span.enter();
        let clock = std::time::Instant::now();
        let (mut result, samples) = handle_execute(world, *scene, &header, sample.payload());
        result.compute_ns = clock.elapsed().as_nanos() as u64;
        drop(sample);
        ports
            .exec_tx
            .send_with(samples.len(), result, |h| h.header.stamp(), |i| samples[i])?;
        if result.status == Status::Ok as u32 {
            publish_scene(ports, world, &header.header)?;
        }
    }
    Ok(())
}

fn publish_scene<S: Service>(
    ports: &SimulatorPorts<S>,
    world: &SimWorld,
    cause: &MsgHeader,
) -> Result<(), IpcError> {
    let (mut scene, words) = world.scene_state();
    scene.header = MsgHeader::reply_to(cause);
    ports.scene_tx.send_slice(scene, |_| {}, &words)
}

/// Serves a reset; `scene` becomes the request's trace id when it succeeds and none when it
/// does not (whatever was planned on the scene before is stale either way).
fn handle_reset(
    world: &mut SimWorld,
    scene: &mut Option<u64>,
    request: &ResetRequest,
    mesh: &[MeshWord],
) -> ResetResult {
    *scene = None;
    let mut reply = ResetResult {
        header: MsgHeader::reply_to(&request.header),
        status: Status::Ok as u32,
        settled_pose: Pose7::IDENTITY,
        moved_m: 0.0,
        rotated_rad: 0.0,
        reason: FixedText::default(),
    };
    let shape = match request.validate(mesh) {
        Ok(s) => s,
        Err(e) => {
            tracing::warn!("rejected reset request: {e}");
            reply.status = Status::Rejected as u32;
            reply.reason = FixedText::new(&e.to_string());
            return reply;
        }
    };
    match world.reset(&shape, &request.pose.to_isometry(), request.settle_s) {
        Ok(report) => {
            reply.settled_pose = Pose7::from_isometry(&report.settled);
            reply.moved_m = report.moved_m;
            reply.rotated_rad = report.rotated_rad;
            *scene = Some(request.header.trace_id);
        }
        Err(e) => {
            tracing::warn!("reset failed: {e}");
            reply.status = Status::Failed as u32;
            reply.reason = FixedText::new(&e.to_string());
        }
    }
    reply.header.stamp();
    reply
}

/// Why an execute request made for scene `requested` may not run on the `current` one, if so.
fn stale_scene(current: Option<u64>, requested: u64) -> Option<String> {
    match current {
        Some(id) if id == requested => None,
        Some(id) => Some(format!(
            "stale scene: the trajectory was made for scene {requested:#x}, the current scene \
             is {id:#x} (reset since)"
        )),
        None => Some(format!(
            "stale scene: the trajectory was made for scene {requested:#x}, no scene is set up \
             (none reset since the simulator started, or the last reset failed)"
        )),
    }
}

/// Serves an execute request on the current scene `scene`.
fn handle_execute(
    world: &mut SimWorld,
    scene: Option<u64>,
    header: &ExecuteHeader,
    waypoints: &[JointWaypoint],
) -> (ExecuteResultHeader, Vec<ContactSample>) {
    let mut result = ExecuteResultHeader {
        header: MsgHeader::reply_to(&header.header),
        ..Default::default()
    };
    let fail = |mut r: ExecuteResultHeader, status: Status, why: String| {
        tracing::warn!(
            "execute request {}: {why}",
            if status == Status::Rejected {
                "rejected"
            } else {
                "failed"
            }
        );
        r.status = status as u32;
        r.reason = FixedText::new(&why);
        (r, Vec::new())
    };
    if let Err(e) = header.validate(waypoints) {
        return fail(result, Status::Rejected, e.to_string());
    }
    if let Some(why) = stale_scene(scene, header.scene_id) {
        return fail(result, Status::Rejected, why);
    }
    if let Some(pose) = header.reset_to() {
        // `execute` checks the motion itself; a reset it asks for must not happen first.
        if let Err(e) = world.check_motion(waypoints) {
            return fail(result, Status::Rejected, e.to_string());
        }
        let Some(shape) = world.object_shape().cloned() else {
            return fail(
                result,
                Status::Rejected,
                "reset_object set but no object in the scene".into(),
            );
        };
        if let Err(e) = world.reset(&shape, &pose, 0.0) {
            return fail(result, Status::Failed, e.to_string());
        }
    }
    match world.execute(waypoints, header.settle_after_s) {
        Ok(report) => {
            result.status = Status::Ok as u32;
            result.n_samples = report.samples.len() as u32;
            result.start_pose = Pose7::from_isometry(&report.start_pose);
            result.final_pose = Pose7::from_isometry(&report.final_pose);
            result.max_object_speed_mps = report.max_object_speed_mps;
            result.lowest_z_m = report.lowest_z_m;
            (result, report.samples)
        }
        Err(e) if e.is_refusal() => fail(result, Status::Rejected, e.to_string()),
        Err(e) => fail(result, Status::Failed, e.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use robot::ArmJoints;
    use shared_types::ObjectShape;
    use shared_types::messages::ShapeDesc;

    fn reset(world: &mut SimWorld, scene: &mut Option<u64>, trace_id: u64, x: f64) -> ResetResult {
        let (shape, mesh) = ShapeDesc::from_shape(&ObjectShape::Cuboid { dims: [0.05; 3] });
        let request = ResetRequest {
            header: MsgHeader::new(trace_id, 1),
            shape,
            pose: Pose7 {
                pos: [x, 0.0, 0.025],
                quat_xyzw: [0.0, 0.0, 0.0, 1.0],
            },
            settle_s: 0.0,
        };
        handle_reset(world, scene, &request, &mesh)
    }

    /// A world with a box reset as scene 0xa.
    fn world_on_scene_a(config: &Config) -> (SimWorld, Option<u64>) {
        let mut world = SimWorld::new(config).unwrap();
        let mut scene = None;
        assert_eq!(
            reset(&mut world, &mut scene, 0xa, 0.40).status,
            Status::Ok as u32
        );
        (world, scene)
    }

    fn hold_request(scene_id: u64, config: &Config) -> (ExecuteHeader, Vec<JointWaypoint>) {
        let waypoints: Vec<JointWaypoint> = [0.0, 0.2]
            .iter()
            .map(|&t_s| JointWaypoint::new(t_s, config.robot.home_right, config.robot.home_left, 0))
            .collect();
        let header = ExecuteHeader::new(
            MsgHeader::new(scene_id, 2),
            scene_id,
            waypoints.len(),
            None,
            0.0,
        );
        (header, waypoints)
    }

    /// Issue 14, defect 2: a task the driver gave up on could execute its plan on the next
    /// problem's scene.
    #[test]
    fn a_plan_made_for_an_earlier_scene_is_refused_on_a_later_one() {
        let config = Config::default_config();
        let (mut world, mut scene) = world_on_scene_a(&config);
        assert_eq!(scene, Some(0xa));
        let (on_a, waypoints) = hold_request(0xa, &config);
        let (done, _) = handle_execute(&mut world, scene, &on_a, &waypoints);
        assert_eq!(done.status, Status::Ok as u32, "{}", done.reason.as_str());

        assert_eq!(
            reset(&mut world, &mut scene, 0xb, 0.45).status,
            Status::Ok as u32
        );
        let before = world.object_pose().unwrap();
        let (refused, samples) = handle_execute(&mut world, scene, &on_a, &waypoints);
        assert_eq!(refused.status, Status::Rejected as u32);
        assert!(samples.is_empty());
        let reason = refused.reason.as_str();
        assert!(
            reason.contains("stale scene") && reason.contains("0xa") && reason.contains("0xb"),
            "{reason}"
        );
        assert_eq!(
            world.object_pose().unwrap(),
            before,
            "nothing was simulated"
        );

        let (on_b, _) = hold_request(0xb, &config);
        let (done, _) = handle_execute(&mut world, scene, &on_b, &waypoints);
        assert_eq!(done.status, Status::Ok as u32, "{}", done.reason.as_str());
    }

    #[test]
    fn no_plan_runs_before_a_reset_or_after_a_failed_one() {
        let config = Config::default_config();
        let mut world = SimWorld::new(&config).unwrap();
        let mut scene = None;
        let (on_a, waypoints) = hold_request(0xa, &config);
        let (refused, _) = handle_execute(&mut world, scene, &on_a, &waypoints);
        assert_eq!(refused.status, Status::Rejected as u32);
        assert!(
            refused.reason.as_str().contains("no scene"),
            "{}",
            refused.reason.as_str()
        );

        assert_eq!(
            reset(&mut world, &mut scene, 0xa, 0.40).status,
            Status::Ok as u32
        );
        let bad = reset(&mut world, &mut scene, 0xc, f64::NAN);
        assert_eq!(bad.status, Status::Rejected as u32);
        assert_eq!(scene, None, "a refused reset leaves no scene to execute on");
        let (refused, _) = handle_execute(&mut world, scene, &on_a, &waypoints);
        assert_eq!(refused.status, Status::Rejected as u32);
    }

    /// A right arm pose touching the body or the left arm at home, found on a grid of the
    /// right arm's first joints.
    fn self_colliding_right_arm(config: &Config) -> ArmJoints {
        let model = robot::RobotModel::bundled().unwrap();
        let checker = robot::collision::CollisionChecker::new(&model, 0.0);
        let left = robot::Joints::from_column_slice(&config.robot.home_left);
        let (lo, hi) = (model.right.lower(), model.right.upper());
        let grid = |k: usize, i: usize| lo[k] + (hi[k] - lo[k]) * i as f64 / 8.0;
        for (a, b, c) in
            (0..=8).flat_map(|a| (0..=8).flat_map(move |b| (0..=8).map(move |c| (a, b, c))))
        {
            let mut q = config.robot.home_right;
            (q[0], q[1], q[3]) = (grid(0, a), grid(1, b), grid(3, c));
            if checker
                .self_collision(&robot::Joints::from_column_slice(&q), &left)
                .is_err()
            {
                return q;
            }
        }
        panic!("no self-colliding pose on the grid");
    }

    /// Issue 25, finding 8: an execute request moved the robot along any finite trajectory, with
    /// no check of joint limits, speeds or collisions.
    #[test]
    fn a_forged_execute_request_past_a_limit_too_fast_self_colliding_or_jumping_is_refused() {
        let config = Config::default_config();
        let (mut world, scene) = world_on_scene_a(&config);
        let (header, _) = hold_request(0xa, &config);
        let (home_r, home_l) = (config.robot.home_right, config.robot.home_left);
        let upper = robot::RobotModel::bundled().unwrap().right.upper();
        let to = |t_s: f64, q_right: ArmJoints| {
            vec![
                JointWaypoint::new(0.0, home_r, home_l, 0),
                JointWaypoint::new(t_s, q_right, home_l, 0),
            ]
        };
        let mut past_limit = home_r;
        past_limit[2] = upper[2] + 0.3;
        let mut fast = home_r;
        fast[0] += 0.5;
        let mut elsewhere = to(1.0, home_r);
        elsewhere[0].q_left[4] += 0.2;
        let cases = [
            (to(30.0, past_limit), "outside its limits"),
            (to(0.01, fast), "rad/s"),
            (to(30.0, self_colliding_right_arm(&config)), "hits itself"),
            (elsewhere, "starts"),
        ];
        let (pose, arms) = (world.object_pose().unwrap(), world.arm_joints());
        for (waypoints, why) in cases {
            let mut header = header;
            header.n_waypoints = waypoints.len() as u32;
            let (refused, samples) = handle_execute(&mut world, scene, &header, &waypoints);
            let reason = refused.reason.as_str();
            assert_eq!(refused.status, Status::Rejected as u32, "{reason}");
            assert!(reason.contains(why) && reason.contains("yumi_"), "{reason}");
            assert!(samples.is_empty());
            assert_eq!(
                world.object_pose().unwrap(),
                pose,
                "the object did not move"
            );
            assert_eq!(world.arm_joints(), arms, "the arms did not move");
        }
        let (hold, waypoints) = hold_request(0xa, &config);
        let (done, _) = handle_execute(&mut world, scene, &hold, &waypoints);
        assert_eq!(done.status, Status::Ok as u32, "{}", done.reason.as_str());
    }
}
