//! The planner process's event loop: keeps the camera's latest clouds, learns sampler and
//! registration workers from their hellos, and serves planning tasks one at a time — the tree
//! search of [`crate::search`] fed by the worker pools, then the plan's execution in the
//! simulator. Generic over the iceoryx2 service kind.

use std::collections::{HashMap, VecDeque};
use std::time::{Duration, Instant};

use iceoryx2::node::Node;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use nalgebra::Point3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shared_types::Pose7;
use shared_types::clock::monotonic_ns;
use shared_types::config::Config;
use shared_types::ipc::{Inbox, IpcError, Outbox, scan_nodes};
use shared_types::messages::{
    Candidate, CandidatesHeader, CloudHeader, ContactSample, ExecuteHeader, ExecuteResultHeader,
    FixedText, JointWaypoint, MAX_MODEL_POINTS, MaskedPoint, MsgHeader, PlanRequest,
    PlanResultHeader, PlanStep, Point3f, RegisterRequestHeader, RegisterResult,
    SampleRequestHeader, SamplerKind, SkillKind, Status, WorkerKind,
};
use shared_types::pool::{Dispatcher, PoolEvent, Registry};
use shared_types::services::ServiceNames;
use thiserror::Error;

use crate::search::{
    CandidateIn, Evaluation, GoalTolerance, Pending, SampleJob, Search, concatenate,
};
use crate::skills::MotionPlanner;

/// Failures of the event loop itself (bad tasks are answered, not raised).
#[derive(Debug, Error)]
pub enum ServeError {
    /// Transport failure.
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

/// Gap between consecutive steps of an executed plan (s).
const STEP_GAP_S: f64 = 0.1;
/// Settle time after the last step before the final pose is read (s).
const SETTLE_AFTER_S: f64 = 0.5;
/// Clouds kept for tasks that arrive after their cloud.
const CLOUD_CACHE: usize = 8;
/// Sampler jobs kept in flight per worker.
const JOBS_PER_WORKER: usize = 2;

/// Longest single wait inside a task, so deadlines and budgets are checked often.
const TASK_TICK: Duration = Duration::from_millis(20);

struct StoredCloud {
    trace_id: u64,
    points: Vec<Point3<f64>>,
    hop_ns: u64,
}

/// The inbox of planning tasks (kept apart from [`Planner`] so the event loop can wait on it
/// while the planner works).
pub struct Tasks<S: Service> {
    rx: Inbox<S, PlanRequest, ()>,
    cloud_rx: Inbox<S, [Point3f], CloudHeader>,
}

impl<S: Service> Tasks<S> {
    /// Subscribes to planning tasks.
    pub fn open(node: &Node<S>, config: &Config) -> Result<Self, IpcError> {
        let names = ServiceNames::new(&config.ipc.service_prefix);
        let limits = config.port_limits();
        Ok(Tasks {
            rx: Inbox::fixed(node, &names.plan_request(), &limits)?,
            cloud_rx: Inbox::slice(node, &names.cloud(), &limits)?,
        })
    }
}

/// The planner's ports, pools and state.
pub struct Planner<S: Service> {
    names: ServiceNames,
    config: Config,
    motion: MotionPlanner,
    result_tx: Outbox<S, [ContactSample], PlanResultHeader>,
    candidates_rx: Inbox<S, [Candidate], CandidatesHeader>,
    registered_rx: Inbox<S, RegisterResult, ()>,
    exec_tx: Outbox<S, [JointWaypoint], ExecuteHeader>,
    exec_rx: Inbox<S, [ContactSample], ExecuteResultHeader>,
    registry: Registry<S>,
    samplers: Dispatcher<S, Point3f, SampleRequestHeader>,
    registrations: Dispatcher<S, MaskedPoint, RegisterRequestHeader>,
    clouds: VecDeque<StoredCloud>,
    exec_seq: u64,
}

impl<S: Service> Planner<S>
where
    iceoryx2::port::listener::Listener<S>: SynchronousMultiplexing,
{
    /// Opens every port under the configured prefix.
    pub fn open(node: &Node<S>, config: &Config, motion: MotionPlanner) -> Result<Self, IpcError> {
        let names = ServiceNames::new(&config.ipc.service_prefix);
        let limits = config.port_limits();
        let p = &config.planner;
        let deadline = Duration::from_secs_f64(p.job_deadline_s);
        let pool = shared_types::pool::pool_limits(&limits);
        Ok(Planner {
            result_tx: Outbox::slice(node, &names.plan_result(), &limits, 4096)?,
            candidates_rx: Inbox::slice(node, &names.sampler_results(), &pool)?,
            registered_rx: Inbox::fixed(node, &names.registration_results(), &pool)?,
            exec_tx: Outbox::slice(node, &names.execute_request(), &limits, 4096)?,
            exec_rx: Inbox::slice(node, &names.execute_result(), &limits)?,
            registry: Registry::open(
                node,
                &names,
                &limits,
                Duration::from_secs_f64(p.worker_timeout_s),
            )?,
            samplers: Dispatcher::new(
                WorkerKind::Sampler,
                ServiceNames::sampler_jobs,
                &names,
                &pool,
                MAX_MODEL_POINTS,
                deadline,
            ),
            registrations: Dispatcher::new(
                WorkerKind::Registration,
                ServiceNames::registration_jobs,
                &names,
                &pool,
                MAX_MODEL_POINTS,
                deadline,
            ),
            names,
            config: config.clone(),
            motion,
            clouds: VecDeque::new(),
            exec_seq: 0,
        })
    }

    /// Serves tasks until the process is asked to stop (SIGINT / SIGTERM).
    pub fn run(&mut self, node: &Node<S>, tasks: &Tasks<S>) -> Result<(), ServeError> {
        shared_types::ipc::event_loop(&[&tasks.rx.listener, &tasks.cloud_rx.listener], || {
            self.on_wake(node, tasks)
        })
    }

    /// Handles whatever is pending: pool changes, clouds, tasks.
    pub fn on_wake(&mut self, node: &Node<S>, tasks: &Tasks<S>) -> Result<(), ServeError> {
        self.refresh_pool(node)?;
        self.store_clouds(tasks)?;
        while let Some(sample) = tasks.rx.try_receive()? {
            let request = *sample;
            drop(sample);
            let span = tracing::info_span!("task", trace_id = request.header.trace_id);
            let _enter = span.enter();
            let (header, contacts) = self.run_task(node, tasks, &request);
            self.result_tx.send_with(
                contacts.len(),
                header,
                |h| h.header.stamp(),
                |i| contacts[i],
            )?;
            self.refresh_pool(node)?;
        }
        Ok(())
    }

    fn refresh_pool(&mut self, node: &Node<S>) -> Result<(), IpcError> {
        let events = self.registry.refresh()?;
        let mut cleanup = false;
        for e in events {
            match e {
                PoolEvent::Joined(w) => tracing::info!(
                    "{} worker {:016x} (pid {}) joined",
                    kind_name(w.kind, w.flavour),
                    w.id,
                    w.pid
                ),
                PoolEvent::Gone(w, why) => {
                    tracing::warn!(
                        "{} worker {:016x} (pid {}) gone: {why}",
                        kind_name(w.kind, w.flavour),
                        w.id,
                        w.pid
                    );
                    self.samplers.worker_gone(node, &self.registry, w.id);
                    self.registrations.worker_gone(node, &self.registry, w.id);
                    cleanup |= why != "left";
                }
            }
        }
        if cleanup {
            // A dead worker's node, ports and shared memory are removed.
            let (_, cleaned) = scan_nodes::<S>(self.names.prefix());
            if cleaned > 0 {
                tracing::info!("cleaned the resources of {cleaned} dead node(s)");
            }
        }
        Ok(())
    }

    fn store_clouds(&mut self, tasks: &Tasks<S>) -> Result<(), IpcError> {
        while let Some(sample) = tasks.cloud_rx.try_receive()? {
            let header = *sample.user_header();
            let hop_ns = monotonic_ns().saturating_sub(header.header.t_send_ns);
            if let Err(e) = header.validate(sample.payload()) {
                tracing::warn!("rejected cloud: {e}");
                continue;
            }
            let n = header.n_sampled as usize;
            let points = sample.payload()[..n]
                .iter()
                .map(|p| Point3::new(p.x as f64, p.y as f64, p.z as f64))
                .collect();
            self.clouds.push_back(StoredCloud {
                trace_id: header.header.trace_id,
                points,
                hop_ns,
            });
            while self.clouds.len() > CLOUD_CACHE {
                self.clouds.pop_front();
            }
        }
        Ok(())
    }

    /// The cloud of `trace_id`, waiting for it up to the request deadline.
    fn cloud_for(
        &mut self,
        tasks: &Tasks<S>,
        trace_id: u64,
    ) -> Result<(Vec<Point3<f64>>, u64), String> {
        let deadline = Instant::now() + self.config.request_timeout();
        loop {
            self.store_clouds(tasks).map_err(|e| e.to_string())?;
            if let Some(c) = self.clouds.iter().rev().find(|c| c.trace_id == trace_id) {
                return Ok((c.points.clone(), c.hop_ns));
            }
            if shared_types::ipc::termination_requested() {
                return Err("interrupted".into());
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(format!(
                    "no camera cloud for trace {trace_id:#x} within {:.0} s",
                    self.config.ipc.request_timeout_s
                ));
            }
            let _ = tasks
                .cloud_rx
                .listener
                .timed_wait(|_| {}, (deadline - now).min(TASK_TICK));
        }
    }

    /// Plans (and executes) one task; always returns an answer.
    fn run_task(
        &mut self,
        node: &Node<S>,
        tasks: &Tasks<S>,
        request: &PlanRequest,
    ) -> (PlanResultHeader, Vec<ContactSample>) {
        let mut out = PlanResultHeader {
            header: MsgHeader::reply_to(&request.header),
            status: Status::Ok as u32,
            ..Default::default()
        };
        let fail = |mut out: PlanResultHeader, status: Status, why: &str| {
            tracing::warn!("task {:#x}: {why}", out.header.trace_id);
            out.status = status as u32;
            out.reason = FixedText::new(why);
            (out, Vec::new())
        };
        if let Err(e) = request.validate() {
            return fail(out, Status::Rejected, &e.to_string());
        }
        let started = Instant::now();
        let (cloud, hop_ns) = match self.cloud_for(tasks, request.header.trace_id) {
            Ok(c) => c,
            Err(why) => return fail(out, Status::Failed, &why),
        };
        out.timings.cloud_hop_ns = hop_ns;
        let skeleton = match request.skills() {
            Ok(s) => s,
            Err(e) => return fail(out, Status::Rejected, &e.to_string()),
        };
        let outcome = self.search(node, request, &skeleton, cloud, &mut out, started);
        out.timings.planning_ns = started.elapsed().as_nanos() as u64;
        let steps = match outcome {
            Ok(Some(steps)) => steps,
            Ok(None) => return (out, Vec::new()),
            Err(why) => return fail(out, Status::Failed, &why),
        };
        out.planned = 1;
        out.n_steps = steps.len() as u32;
        for (slot, s) in out.steps.iter_mut().zip(&steps) {
            *slot = PlanStep {
                skill: s.params.skill as u32,
                n_waypoints: s.plan.waypoints.len() as u32,
                palm_right: s
                    .params
                    .palm_right
                    .as_ref()
                    .map_or(Pose7::IDENTITY, Pose7::from_isometry),
                palm_left: s
                    .params
                    .palm_left
                    .as_ref()
                    .map_or(Pose7::IDENTITY, Pose7::from_isometry),
                transform: Pose7::from_isometry(&s.params.transform),
            };
        }
        tracing::info!(
            "planned {} step(s) in {:.2} s with {} samples",
            steps.len(),
            started.elapsed().as_secs_f64(),
            out.samples
        );
        if request.execute != 1 {
            return (out, Vec::new());
        }
        let waypoints = concatenate(&steps, STEP_GAP_S);
        match self.execute(request, &waypoints, &mut out) {
            Ok(contacts) => (out, contacts),
            Err(why) => {
                out.reason = FixedText::new(&why);
                tracing::warn!("execution failed: {why}");
                (out, Vec::new())
            }
        }
    }

    /// The tree search; `Ok(None)` when the budget ran out (the reason is set in `out`).
    fn search(
        &mut self,
        node: &Node<S>,
        request: &PlanRequest,
        skeleton: &[SkillKind],
        cloud: Vec<Point3<f64>>,
        out: &mut PlanResultHeader,
        started: Instant,
    ) -> Result<Option<Vec<crate::search::PlannedStep>>, String> {
        let p = self.config.planner.clone();
        let budget = Duration::from_secs_f64(if request.budget_s > 0.0 {
            request.budget_s
        } else {
            p.budget_s
        });
        let max_samples = if request.max_samples > 0 {
            request.max_samples
        } else {
            p.max_samples as u64
        };
        let worker_wait = Duration::from_secs_f64(p.worker_wait_s);
        let barren_after = p.barren_after_failed_jobs;
        let flavour = (request.sampler_flavour != 0).then_some(request.sampler_flavour);
        let flavour_name = flavour
            .and_then(SamplerKind::from_code)
            .map_or("any".to_string(), |f| f.name().to_string());
        let tolerance = GoalTolerance {
            pos_m: p.goal_pos_tol_m,
            ori_rad: p.goal_ori_tol_deg.to_radians(),
        };
        let Planner {
            names,
            motion,
            samplers,
            registrations,
            registry,
            candidates_rx,
            registered_rx,
            ..
        } = self;
        let mut search = Search::new(
            motion,
            skeleton,
            cloud,
            request.goal_transform.to_isometry(),
            tolerance,
        )
        .map_err(|e| e.to_string())?
        .with_barren_after(barren_after);
        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<S>()
            .map_err(|e| format!("waitset: {e:?}"))?;
        let _g1 = waitset
            .attach_notification(&candidates_rx.listener)
            .map_err(|e| format!("waitset: {e:?}"))?;
        let _g2 = waitset
            .attach_notification(&registered_rx.listener)
            .map_err(|e| format!("waitset: {e:?}"))?;
        let trace = request.header.trace_id;
        let mut rng = ChaCha8Rng::seed_from_u64(request.seed);
        let mut queue = SampleQueue {
            jobs: HashMap::new(),
            trace,
            n_candidates: p.candidates_per_job as u32,
            flavour,
        };
        let mut register_jobs: HashMap<u64, (SampleJob, Pending)> = HashMap::new();
        let resent_before = samplers.resent() + registrations.resent();
        let mut sampler_hops = HopStats::default();
        let mut registration_hops = HopStats::default();
        let mut wait_began_ns;
        let mut more = false;
        let result = 'search: loop {
            if started.elapsed() >= budget {
                out.reason = FixedText::new(&format!(
                    "budget of {:.1} s spent after {} samples (nodes per step {}; {})",
                    budget.as_secs_f64(),
                    search.samples(),
                    search.buffer_sizes(),
                    top_rejections(search.rejections(), skeleton)
                ));
                break Ok(None);
            }
            if search.samples() >= max_samples {
                out.reason = FixedText::new(&format!(
                    "sample cap of {max_samples} reached (nodes per step {}; {})",
                    search.buffer_sizes(),
                    top_rejections(search.rejections(), skeleton)
                ));
                break Ok(None);
            }
            queue.top_up(node, registry, samplers, &search, &mut rng);
            if search.exhausted() && samplers.outstanding() == 0 && registrations.outstanding() == 0
            {
                out.reason = FixedText::new(&format!(
                    "no node left to sample after {} samples: {} node(s) dropped after \
                     {barren_after} sampler jobs each came back without a candidate (nodes per \
                     step {}; {})",
                    search.samples(),
                    search.barren(),
                    search.buffer_sizes(),
                    top_rejections(search.rejections(), skeleton)
                ));
                break Ok(None);
            }
            // Wait unless the last round left results unread (their wake-ups were consumed).
            let remaining = budget.saturating_sub(started.elapsed());
            wait_began_ns = monotonic_ns();
            let woke = (!more).then(|| {
                waitset.wait_and_process_once_with_timeout(
                    |_| CallbackProgression::Continue,
                    remaining.min(TASK_TICK),
                )
            });
            let woke_ns = monotonic_ns();
            if matches!(
                woke,
                Some(Ok(
                    WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt
                ))
            ) || shared_types::ipc::termination_requested()
            {
                shared_types::ipc::note_termination();
                break Err("interrupted".to_string());
            }
            let _ = candidates_rx.listener.try_wait(|_| {});
            let _ = registered_rx.listener.try_wait(|_| {});

            // Candidates: one sampler result a round, so registrations, pool upkeep and the
            // budget are seen to between batches however fast the samplers answer.
            more = false;
            while !more {
                let sample = match candidates_rx.try_receive() {
                    Ok(Some(s)) => s,
                    Ok(None) => break,
                    Err(e) => break 'search Err(e.to_string()),
                };
                let h = *sample.user_header();
                if h.header.trace_id != trace {
                    continue;
                }
                let Some(done) = samplers.complete(h.header.seq) else {
                    continue;
                };
                let Some(job) = queue.jobs.remove(&h.header.seq) else {
                    continue;
                };
                out.timings.sampler_jobs += 1;
                out.timings.sampler_round_trip_ns += done.sent_at.elapsed().as_nanos() as u64;
                sampler_hops.add(h.header.t_send_ns, h.job_idle_ns, wait_began_ns, woke_ns);
                out.timings.sampler_compute_ns += h.compute_ns;
                more = true;
                let failed = h.status != Status::Ok as u32
                    || sample.payload().len() != h.n_candidates as usize;
                if failed {
                    search.sampler_failed(job.node);
                } else {
                    search.sampler_answered(job.node);
                }
                // Hand the worker its next job before checking these candidates, so it samples
                // while the planner checks.
                queue.top_up(node, registry, samplers, &search, &mut rng);
                if failed {
                    continue;
                }
                let candidates: Vec<Candidate> = sample.payload().to_vec();
                drop(sample);
                for c in &candidates {
                    if started.elapsed() >= budget {
                        break;
                    }
                    if c.validate(job.cloud.len()).is_err() {
                        search.count_rejection(job.step, "bad_candidate");
                        continue;
                    }
                    let candidate = candidate_in(c, job.skill, job.cloud.len());
                    let clock = Instant::now();
                    let e = search.evaluate(&job, &candidate);
                    out.timings.feasibility_ns += clock.elapsed().as_nanos() as u64;
                    match e {
                        Evaluation::Goal(_) => break 'search Ok(search.solution()),
                        Evaluation::NeedsRegistration(pending) => {
                            let header = RegisterRequestHeader {
                                header: MsgHeader::new(trace, 0),
                                target_worker: 0,
                                n_points: job.cloud.len() as u32,
                                reserved: 0,
                            };
                            let payload = job
                                .cloud
                                .iter()
                                .zip(&candidate.mask)
                                .map(|(p, m)| MaskedPoint {
                                    p: to_point3f(p),
                                    mask: *m as u32,
                                })
                                .collect();
                            let seq = registrations.submit(node, registry, header, payload, None);
                            register_jobs.insert(seq, (job.clone(), pending));
                        }
                        Evaluation::Child(_) | Evaluation::Rejected(_) => {}
                    }
                }
            }

            // Registered subgoals.
            loop {
                if started.elapsed() >= budget {
                    break;
                }
                let r = match registered_rx.try_receive() {
                    Ok(Some(s)) => *s,
                    Ok(None) => break,
                    Err(e) => break 'search Err(e.to_string()),
                };
                if r.header.trace_id != trace {
                    continue;
                }
                let Some(done) = registrations.complete(r.header.seq) else {
                    continue;
                };
                let Some((job, pending)) = register_jobs.remove(&r.header.seq) else {
                    continue;
                };
                out.timings.registration_jobs += 1;
                out.timings.registration_round_trip_ns += done.sent_at.elapsed().as_nanos() as u64;
                registration_hops.add(r.header.t_send_ns, r.job_idle_ns, wait_began_ns, woke_ns);
                out.timings.registration_compute_ns += r.compute_ns;
                if r.status != Status::Ok as u32 || r.transform.validate("register").is_err() {
                    search.registration_failed(&job);
                    continue;
                }
                let clock = Instant::now();
                let e = search.evaluate_registered(&job, pending, r.transform.to_isometry());
                out.timings.feasibility_ns += clock.elapsed().as_nanos() as u64;
                if let Evaluation::Goal(_) = e {
                    break 'search Ok(search.solution());
                }
            }

            // Pool upkeep: joins, deaths, overdue jobs, starvation.
            match registry.refresh() {
                Ok(events) => {
                    let mut dead = false;
                    for e in events {
                        if let PoolEvent::Gone(w, why) = e {
                            tracing::warn!("worker {:016x} gone during a task: {why}", w.id);
                            samplers.worker_gone(node, registry, w.id);
                            registrations.worker_gone(node, registry, w.id);
                            dead |= why != "left";
                        } else if let PoolEvent::Joined(w) = e {
                            tracing::info!(
                                "{} worker {:016x} joined",
                                kind_name(w.kind, w.flavour),
                                w.id
                            );
                        }
                    }
                    if dead {
                        scan_nodes::<S>(names.prefix());
                    }
                }
                Err(e) => break Err(e.to_string()),
            }
            samplers.maintain(node, registry);
            registrations.maintain(node, registry);
            if samplers.starved_for().is_some_and(|t| t >= worker_wait) {
                break Err(format!(
                    "no sampler worker of kind {flavour_name} alive for {:.1} s",
                    worker_wait.as_secs_f64()
                ));
            }
            if registrations
                .starved_for()
                .is_some_and(|t| t >= worker_wait)
            {
                break Err(format!(
                    "no registration worker alive for {:.1} s",
                    worker_wait.as_secs_f64()
                ));
            }
        };
        out.samples = search.samples();
        out.nodes = search.nodes() as u64;
        out.timings.sampler_transport_ns = sampler_hops.total_ns();
        out.timings.registration_transport_ns = registration_hops.total_ns();
        out.timings.sampler_waited_transport_ns = sampler_hops.waited_ns();
        out.timings.registration_waited_transport_ns = registration_hops.waited_ns();
        out.timings.resent_jobs = samplers.resent() + registrations.resent() - resent_before;
        samplers.cancel_all();
        registrations.cancel_all();
        result
    }

    /// Sends the plan to the simulator and fills in its report.
    fn execute(
        &mut self,
        request: &PlanRequest,
        waypoints: &[JointWaypoint],
        out: &mut PlanResultHeader,
    ) -> Result<Vec<ContactSample>, String> {
        self.exec_seq += 1;
        let header = ExecuteHeader {
            header: MsgHeader {
                seq: self.exec_seq,
                ..MsgHeader::reply_to(&request.header)
            },
            n_waypoints: waypoints.len() as u32,
            reset_object: 0,
            object_pose: Pose7::IDENTITY,
            settle_after_s: SETTLE_AFTER_S,
        };
        let clock = Instant::now();
        self.exec_tx
            .send_slice(header, |h| h.header.stamp(), waypoints)
            .map_err(|e| e.to_string())?;
        let duration = waypoints.last().map_or(0.0, |w| w.t_s) + SETTLE_AFTER_S;
        let timeout = self.config.request_timeout() + Duration::from_secs_f64(duration);
        let (result, contacts) = self
            .exec_rx
            .wait_for(timeout, |s| {
                let h = s.user_header();
                (h.header.trace_id == header.header.trace_id && h.header.seq == header.header.seq)
                    .then(|| (*h, s.payload().to_vec()))
            })
            .map_err(|e| format!("simulator: {e}"))?;
        out.timings.execute_round_trip_ns = clock.elapsed().as_nanos() as u64;
        out.timings.execute_compute_ns = result.compute_ns;
        if result.status != Status::Ok as u32 {
            return Err(format!("simulator: {}", result.reason.as_str()));
        }
        if contacts.len() != result.n_samples as usize {
            return Err("simulator: contact sample count mismatch".into());
        }
        out.executed = 1;
        out.start_pose = result.start_pose;
        out.final_pose = result.final_pose;
        out.max_object_speed_mps = result.max_object_speed_mps;
        out.lowest_z_m = result.lowest_z_m;
        out.n_contacts = contacts.len() as u32;
        Ok(contacts)
    }
}

/// The sampler jobs of one task in flight, by sequence number, and what every new one asks.
struct SampleQueue {
    jobs: HashMap<u64, SampleJob>,
    trace: u64,
    n_candidates: u32,
    flavour: Option<u32>,
}

impl SampleQueue {
    /// Sends jobs for the search's next nodes until every live sampler worker of the wanted
    /// flavour has [`JOBS_PER_WORKER`] in hand (one worker's worth while none is known yet),
    /// so a result is waiting whenever the planner has checked the last one.
    fn top_up<S: Service>(
        &mut self,
        node: &Node<S>,
        registry: &Registry<S>,
        samplers: &mut Dispatcher<S, Point3f, SampleRequestHeader>,
        search: &Search<'_>,
        rng: &mut ChaCha8Rng,
    ) {
        let workers = registry
            .alive(WorkerKind::Sampler)
            .filter(|w| self.flavour.is_none_or(|f| f == w.flavour))
            .count();
        while samplers.outstanding() < JOBS_PER_WORKER * workers.max(1) {
            let Some(job) = search.next_job(rng) else {
                return;
            };
            let header = SampleRequestHeader {
                header: MsgHeader::new(self.trace, 0),
                target_worker: 0,
                skill: job.skill as u32,
                n_candidates: self.n_candidates,
                n_points: job.cloud.len() as u32,
                has_transform_to_go: job.transform_to_go.is_some() as u32,
                transform_to_go: job
                    .transform_to_go
                    .as_ref()
                    .map_or(Pose7::IDENTITY, Pose7::from_isometry),
                seed: rng.random(),
            };
            let payload = job.cloud.iter().map(to_point3f).collect();
            let seq = samplers.submit(node, registry, header, payload, self.flavour);
            self.jobs.insert(seq, job);
        }
    }
}

/// Transport time of one pool's jobs. A result's one-way hop is measured when it arrived while
/// the planner waited for it (sent during the wait: hop = wake-up − send); results that arrived
/// while the planner was busy checking feasibility waited for the planner, not for the
/// transport. Jobs travel the same publish + notify path the other way, so every job's round
/// trip is taken as twice the mean measured hop ([`HopStats::total_ns`]). The part the planner
/// waited for is, per wait, the hop of the result that ended it plus the time its worker sat
/// idle while that job was on its way ([`shared_types::pool::IdleClock`]): a job that was
/// already queued when the worker got to it cost the wait nothing on the way out
/// ([`HopStats::waited_ns`]).
#[derive(Debug, Default)]
struct HopStats {
    jobs: u64,
    measured_ns: u64,
    measured: u64,
    /// Waited-for transport of every finished wait, summed.
    waited_ns: u64,
    /// The latest wait with a fresh result: (wait began, woke, the first result's send and its
    /// job's idle time).
    wait: Option<(u64, u64, u64, u64)>,
}

impl HopStats {
    fn add(&mut self, result_sent_ns: u64, job_idle_ns: u64, wait_began_ns: u64, woke_ns: u64) {
        self.jobs += 1;
        if !(wait_began_ns..=woke_ns).contains(&result_sent_ns) {
            return;
        }
        self.measured_ns += woke_ns - result_sent_ns;
        self.measured += 1;
        match &mut self.wait {
            Some((began, _, first, idle)) if *began == wait_began_ns => {
                if result_sent_ns < *first {
                    (*first, *idle) = (result_sent_ns, job_idle_ns);
                }
            }
            _ => {
                self.waited_ns += self.pending_ns();
                self.wait = Some((wait_began_ns, woke_ns, result_sent_ns, job_idle_ns));
            }
        }
    }

    fn pending_ns(&self) -> u64 {
        self.wait
            .map_or(0, |(_, woke, first, idle)| woke - first + idle)
    }

    fn total_ns(&self) -> u64 {
        let mean = self.measured_ns.checked_div(self.measured).unwrap_or(0);
        2 * mean * self.jobs
    }

    fn waited_ns(&self) -> u64 {
        self.waited_ns + self.pending_ns()
    }
}

fn to_point3f(p: &Point3<f64>) -> Point3f {
    Point3f::new(p.x as f32, p.y as f32, p.z as f32)
}

/// A wire candidate as the search consumes it: the palms the skill uses, the subgoal if given,
/// else the mask.
fn candidate_in(c: &Candidate, skill: SkillKind, n_points: usize) -> CandidateIn {
    let (right, left) = skill.palms();
    CandidateIn {
        palm_right: right.then(|| c.palm_right.to_isometry()),
        palm_left: left.then(|| c.palm_left.to_isometry()),
        transform: (c.has_transform == 1).then(|| c.transform.to_isometry()),
        mask: c.mask[..n_points].iter().map(|m| *m != 0).collect(),
    }
}

fn kind_name(kind: WorkerKind, flavour: u32) -> String {
    match kind {
        WorkerKind::Registration => "registration".into(),
        WorkerKind::Sampler => format!(
            "{} sampler",
            SamplerKind::from_code(flavour).map_or("unknown", |f| f.name())
        ),
    }
}

/// The four most frequent rejection reasons with their step, for the failure message, e.g.
/// `2:grasp joint_limit 429`.
fn top_rejections(
    r: &std::collections::BTreeMap<(usize, &'static str), u64>,
    skeleton: &[SkillKind],
) -> String {
    let mut v: Vec<(&(usize, &str), &u64)> = r.iter().collect();
    v.sort_by(|a, b| b.1.cmp(a.1));
    if v.is_empty() {
        return "no candidate arrived".into();
    }
    v.iter()
        .take(4)
        .map(|((step, code), n)| {
            let skill = skeleton.get(*step).map_or("?", |s| s.name());
            format!("{}:{skill} {code} {n}", step + 1)
        })
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::HopStats;

    #[test]
    fn hops_count_fresh_results_and_each_wait_once() {
        let mut h = HopStats::default();
        // Wait 100..150: results sent at 130 (its worker idled 4 for the job) and 120 (idled
        // 7) -> hops 20 and 30; the wait's first result is the one sent at 120: 30 + 7.
        h.add(130, 4, 100, 150);
        h.add(120, 7, 100, 150);
        // A result that waited for the busy planner (sent before the wait began): no hop.
        h.add(90, 0, 200, 260);
        // Wait 300..310: one result sent at 305, its job queued at the worker (idle 0).
        h.add(305, 0, 300, 310);
        assert_eq!(h.jobs, 4);
        assert_eq!(h.measured, 3);
        // Mean hop (20 + 30 + 5) / 3 = 18 (integer ns), twice for every job's round trip.
        assert_eq!(h.total_ns(), 2 * 18 * 4);
        // Waited for: each wait's first hop and its job's idle time.
        assert_eq!(h.waited_ns(), (30 + 7) + 5);
    }
}
