//! The one failure criterion of the soil–pile system, shared by the dynamic run
//! ([`simulate`](crate::simulate())) and the static solver ([`pushover`](crate::pushover)):
//! a state whose mudline (pile-head) lateral displacement exceeds
//! [`LIMIT_PER_DIAMETER`] × D has lost its lateral capacity, and the run stops with
//! [`Error::Failure`] instead of reporting a response.
//!
//! Why a displacement limit: once every spring is at capacity the soil adds no stiffness, so
//! the static tangent becomes singular (the static solver stops) while a dynamic run keeps
//! converging on the mass term alone and drifts without bound (kilometres under loads far
//! beyond capacity). A lateral deflection of 0.1 D at the mudline is the usual definition of
//! the ultimate lateral capacity of large-diameter piles (the load at which p-y springs are
//! near their plateau along the upper pile); beyond it the p-y method itself is outside its
//! calibration. The same limit also catches a non-finite state.

use crate::assembly::System;
use crate::error::{Error, Result};

/// The mudline lateral displacement limit as a fraction of the outer diameter D (-).
pub const LIMIT_PER_DIAMETER: f64 = 0.1;

/// Where on a run's path a state lies: its time (dynamic) or load factor (static).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Instant {
    /// Simulated time (s).
    Time(f64),
    /// Static load factor λ (-).
    Factor(f64),
}

impl std::fmt::Display for Instant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Instant::Time(t) => write!(f, "t = {t} s"),
            Instant::Factor(l) => write!(f, "load factor {l}"),
        }
    }
}

/// The mudline lateral displacement limit (m) of a pile of outer diameter `diameter_m`.
pub fn limit_m(diameter_m: f64) -> f64 {
    LIMIT_PER_DIAMETER * diameter_m
}

/// Checks the state `u` of `system` (pile of outer diameter `diameter_m`) at `at` against the
/// criterion: `Ok` while the mudline displacement |(ux, uy)| of node 1 is finite and at most
/// [`limit_m`], [`Error::Failure`] otherwise.
pub fn check(system: &System, u: &[f64], diameter_m: f64, at: Instant) -> Result<()> {
    let [ux, uy, _, _] = system.node_result(u, 0);
    let displacement_m = ux.hypot(uy);
    let limit = limit_m(diameter_m);
    if displacement_m <= limit {
        Ok(())
    } else {
        Err(Error::Failure {
            at,
            displacement_m,
            limit_m: limit,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Model;

    #[test]
    fn limit_is_a_tenth_of_the_diameter_and_nan_fails() {
        let model = Model::default();
        let system = System::new(&model).unwrap();
        let d = model.pile.outer_diameter;
        let mut u = vec![0.0; system.dofs.len()];
        let ux = system.dofs.index(0, 0, 0);
        u[ux] = 0.95;
        assert!(check(&system, &u, d, Instant::Time(1.0)).is_ok());
        u[ux] = 0.9501;
        let e = check(&system, &u, d, Instant::Time(1.5)).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("t = 1.5 s") && text.contains("0.1 D = 0.9500 m"),
            "{text}"
        );
        u[ux] = f64::NAN;
        assert!(check(&system, &u, d, Instant::Factor(0.5)).is_err());
    }
}
