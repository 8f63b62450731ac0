//! Every service name of the pipeline, in one place, under a configurable prefix (so two
//! pipelines can run on one machine). Each pub/sub service has an event service of the same name
//! that its publishers notify after sending.

/// Service names of one pipeline instance.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    prefix: String,
}

impl ServiceNames {
    /// Names under `prefix` (e.g. `rpo`, or a unique one per test).
    pub fn new(prefix: &str) -> Self {
        ServiceNames {
            prefix: prefix.trim_end_matches('/').to_string(),
        }
    }

    /// The prefix.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    fn join(&self, tail: &str) -> String {
        format!("{}/{}", self.prefix, tail)
    }

    /// `SceneState` published by the simulator.
    pub fn scene(&self) -> String {
        self.join("simulator/scene")
    }
    /// `ResetRequest`s to the simulator.
    pub fn reset_request(&self) -> String {
        self.join("simulator/reset/request")
    }
    /// `ResetResult`s from the simulator.
    pub fn reset_result(&self) -> String {
        self.join("simulator/reset/result")
    }
    /// Execute requests (`ExecuteHeader` + `[JointWaypoint]`) to the simulator.
    pub fn execute_request(&self) -> String {
        self.join("simulator/execute/request")
    }
    /// Execute results (`ExecuteResultHeader` + `[ContactSample]`) from the simulator.
    pub fn execute_result(&self) -> String {
        self.join("simulator/execute/result")
    }
    /// `PointCloud` (`CloudHeader` + `[Point3f]`) published by the camera.
    pub fn cloud(&self) -> String {
        self.join("camera/cloud")
    }
    /// Worker announcements (`WorkerHello`).
    pub fn worker_hello(&self) -> String {
        self.join("workers/hello")
    }
    /// Jobs addressed to one sampler worker.
    pub fn sampler_jobs(&self, worker_id: u64) -> String {
        self.join(&format!("sampler/{worker_id:016x}/jobs"))
    }
    /// Candidates from all sampler workers.
    pub fn sampler_results(&self) -> String {
        self.join("sampler/results")
    }
    /// Jobs addressed to one registration worker.
    pub fn registration_jobs(&self, worker_id: u64) -> String {
        self.join(&format!("registration/{worker_id:016x}/jobs"))
    }
    /// Results from all registration workers.
    pub fn registration_results(&self) -> String {
        self.join("registration/results")
    }
    /// Planning tasks (`PlanRequest`) to the planner.
    pub fn plan_request(&self) -> String {
        self.join("planner/request")
    }
    /// Plan results (`PlanResultHeader` + `[ContactSample]`) from the planner.
    pub fn plan_result(&self) -> String {
        self.join("planner/result")
    }
    /// Node name of a process of this pipeline (used to find running processes).
    pub fn node_name(&self, process: &str) -> String {
        self.join(process)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_live_under_the_prefix() {
        let n = ServiceNames::new("test/abc/");
        for s in [
            n.scene(),
            n.cloud(),
            n.reset_request(),
            n.sampler_jobs(7),
            n.registration_results(),
        ] {
            assert!(s.starts_with("test/abc/"), "{s}");
            assert!(iceoryx2::prelude::ServiceName::new(&s).is_ok());
        }
        assert_ne!(n.sampler_jobs(1), n.sampler_jobs(2));
    }
}
