//! Library side of the sensor driver processes: what the Hokuyo SCIP 2.0
//! driver (`mfnav-urg-driver`) and the sensor emulator serving a running
//! simulation (`mfnav-urg-sim`) do, kept out of the binaries so it can be
//! tested without processes.
//!
//! * [`clock`]: follows another process's clock (the stack's odometry or
//!   ground-truth stamps) from the times its samples arrive.
//! * [`urg`]: a SCIP scan as a stack `LaserScan`, and a simulated scan as
//!   the distances a UTM-30LX sends.
//! * [`sim_driver`]: the whole `mfnav-sim-driver` process as a function, so
//!   that `mfnav` can run it too (an installed stack has one binary).

#![forbid(unsafe_code)]

pub mod clock;
pub mod sim_driver;
pub mod urg;
