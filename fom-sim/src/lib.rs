//! fom-sim: nonlinear monopile–soil finite-element model (work in progress, see issue 2).
