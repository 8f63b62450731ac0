//! Wrist turns: the two wrist joints whose range exceeds a full turn give one palm pose two
//! configurations; a path that runs out of such a joint's range is retried from the other.

use robot::{Arm, Joints};

use super::verdict::Infeasible;

/// The joints (chain order) whose range exceeds a full turn, so that one pose has two
/// configurations a turn apart: the forearm roll (j4) and the palm roll (j6).
const WRAPPING_JOINTS: [usize; 2] = [4, 6];

/// Which wrapping joints of each arm's entry configuration are turned a full turn (towards the
/// middle of their range). A path that runs out of a wrapping joint's range from one entry may
/// fit from the other: the same palm path, that joint shifted by 2π throughout.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(super) struct WristTurns {
    /// Bit `2·arm + k`: joint `WRAPPING_JOINTS[k]` of `arm` turned.
    turned: u8,
}

impl WristTurns {
    fn bit(arm: Arm, joint: usize) -> Option<u8> {
        let k = WRAPPING_JOINTS.iter().position(|&j| j == joint)?;
        Some(1 << (2 * arm as usize + k))
    }

    /// The first success of `attempt` over the turns that its failures ask for, starting with
    /// none; else the verdict without turns.
    pub(super) fn retrying<T>(
        mut attempt: impl FnMut(WristTurns) -> Result<T, Infeasible>,
    ) -> Result<T, Infeasible> {
        match attempt(WristTurns::default()) {
            Err(first) => Self::retrying_after(first, attempt),
            done => done,
        }
    }

    /// After the verdict `first` without turns: the first success of `attempt` over the turns
    /// the failures ask for, else `first`.
    pub(super) fn retrying_after<T>(
        first: Infeasible,
        mut attempt: impl FnMut(WristTurns) -> Result<T, Infeasible>,
    ) -> Result<T, Infeasible> {
        let mut turns = WristTurns::default();
        let mut last = first.clone();
        while let Some(next) = turns.retry_after(&last) {
            turns = next;
            match attempt(turns) {
                Err(e) => last = e,
                done => return done,
            }
        }
        Err(first)
    }

    /// The turns to try after `e`: one more turned joint when `e` is the range of a wrapping
    /// joint not yet turned; `None` when nothing is left to try.
    pub(super) fn retry_after(self, e: &Infeasible) -> Option<WristTurns> {
        let Infeasible::JointLimit { arm, joint, .. } = e else {
            return None;
        };
        let bit = Self::bit(*arm, *joint)?;
        (self.turned & bit == 0).then_some(WristTurns {
            turned: self.turned | bit,
        })
    }

    /// `q` of `arm` with its turned joints a full turn towards the middle of their range; a
    /// joint limit error if that leaves the range (this entry has no such twin).
    pub(super) fn apply(
        self,
        chain: &robot::ArmChain,
        arm: Arm,
        mut q: Joints,
    ) -> Result<Joints, Infeasible> {
        for joint in WRAPPING_JOINTS {
            let Some(bit) = Self::bit(arm, joint) else {
                continue;
            };
            if self.turned & bit == 0 {
                continue;
            }
            let (lo, hi) = (chain.joints[joint].lower, chain.joints[joint].upper);
            let turn = if q[joint] > 0.5 * (lo + hi) {
                -1.0
            } else {
                1.0
            };
            q[joint] += turn * 2.0 * std::f64::consts::PI;
            if q[joint] < lo || q[joint] > hi {
                return Err(Infeasible::JointLimit {
                    arm,
                    waypoint: 0,
                    joint,
                });
            }
        }
        Ok(q)
    }
}
