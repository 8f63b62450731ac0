//! The camera's event loop: renders a cloud for every `SceneState` and publishes it. Generic over
//! the iceoryx2 service kind so tests can run it in-process.

use std::time::Instant;

use iceoryx2::node::Node;
use iceoryx2::prelude::*;
use shared_types::config::Config;
use shared_types::ipc::{Inbox, IpcError, Outbox};
use shared_types::messages::{CloudHeader, MeshWord, MsgHeader, Point3f, SceneState};
use shared_types::services::ServiceNames;
use thiserror::Error;

use crate::{CameraRig, SceneView, farthest_point_sample};

/// Failures of the event loop itself (bad scenes are logged and skipped).
#[derive(Debug, Error)]
pub enum ServeError {
    /// Transport failure.
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

/// The camera's ports.
pub struct CameraPorts<S: Service> {
    scene_rx: Inbox<S, [MeshWord], SceneState>,
    cloud_tx: Outbox<S, [Point3f], CloudHeader>,
}

impl<S: Service> CameraPorts<S> {
    /// Opens every port under the configured prefix.
    pub fn open(node: &Node<S>, config: &Config) -> Result<Self, IpcError> {
        let names = ServiceNames::new(&config.ipc.service_prefix);
        let limits = config.port_limits();
        Ok(CameraPorts {
            cloud_tx: Outbox::slice(node, &names.cloud(), &limits, 16 * 1024)?,
            scene_rx: Inbox::slice(node, &names.scene(), &limits)?,
        })
    }
}

/// The two clouds published for one scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Downsampled for the models.
    pub sampled: Vec<Point3f>,
    /// The full fused cloud (capped at `ipc.max_cloud_points`).
    pub full: Vec<Point3f>,
}

/// Renders one scene into the published clouds.
pub fn render_frame(rig: &CameraRig, scene: &SceneView, frame_seed: u64, config: &Config) -> Frame {
    let capture = rig.capture(scene, frame_seed);
    let mut full = capture.points;
    if full.len() > config.ipc.max_cloud_points {
        full = farthest_point_sample(&full, config.ipc.max_cloud_points);
    }
    let sampled = farthest_point_sample(&full, config.camera.downsample_points);
    Frame { sampled, full }
}

/// Serves scenes until the process is asked to stop (SIGINT / SIGTERM).
pub fn run<S: Service>(
    ports: &CameraPorts<S>,
    rig: &CameraRig,
    config: &Config,
) -> Result<(), ServeError>
where
    iceoryx2::port::listener::Listener<S>: SynchronousMultiplexing,
{
    shared_types::ipc::event_loop(&[&ports.scene_rx.listener], || {
        serve_pending(ports, rig, config)
    })
}

fn serve_pending<S: Service>(
    ports: &CameraPorts<S>,
    rig: &CameraRig,
    config: &Config,
) -> Result<(), ServeError> {
    while let Some(sample) = ports.scene_rx.try_receive()? {
        let scene = *sample.user_header();
        let span = tracing::debug_span!("frame", trace_id = scene.header.trace_id);
        let _enter = span.enter();
        let view = SceneView::from_scene_state(&scene, sample.payload());
        drop(sample);
        let view = match view {
            Ok(v) => v,
            Err(e) => {
                tracing::warn!("rejected scene (trace {}): {e}", scene.header.trace_id);
                continue;
            }
        };
        let started = Instant::now();
        let frame = render_frame(rig, &view, scene.header.trace_id ^ scene.header.seq, config);
        let header = CloudHeader {
            header: MsgHeader::reply_to(&scene.header),
            n_sampled: frame.sampled.len() as u32,
            n_full: frame.full.len() as u32,
            render_ns: started.elapsed().as_nanos() as u64,
        };
        let n = frame.sampled.len();
        ports.cloud_tx.send_with(
            n + frame.full.len(),
            header,
            |h| h.header.stamp(),
            |i| {
                if i < n {
                    frame.sampled[i]
                } else {
                    frame.full[i - n]
                }
            },
        )?;
        tracing::debug!(
            "published {} + {} points in {:?}",
            n,
            frame.full.len(),
            started.elapsed()
        );
    }
    Ok(())
}
