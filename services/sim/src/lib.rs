//! Simulation of the robot, its sensors and its world, so the stack runs
//! with no robot attached and every run is reproducible from a seed.
//!
//! - [`robot`]: the paper's wheelchair (1.13 x 0.64 m, 1.1 m/s), exact
//!   differential-drive arc integration, command limits, footprint collision.
//! - [`odometry`]: the dead-reckoning error model (per-run systematic wheel,
//!   scale and gyro errors plus per-step random noise) and its named profiles
//!   (`deploy/noise-profiles.toml`).
//! - [`lidar`]: a planar scanner by ray casting on the grid (Hokuyo
//!   UTM-30LX by default) that also sees [`pedestrians`].
//! - [`simulation`]: [`Simulation`] ties them together on a nanosecond sim
//!   clock: `advance(cmd)` moves one scan period and returns a [`Tick`]
//!   (odometry samples, scan, ground truth, status).
//! - [`course`]: corridor worlds around a waypoint course, including the
//!   paper's course (`deploy/worlds/fmt-course`, made by `mfnav course-gen`).
//!
//! Pure library: no clock, no sleeping, no shared memory; the RNG is
//! `rand::rngs::Xoshiro256PlusPlus` seeded per run.

#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod calibration;
pub mod course;
pub mod lidar;
pub mod oblique;
pub mod odometry;
pub mod pedestrians;
pub mod robot;
pub mod simulation;

pub use lidar::{Lidar, LidarProfile};
pub use odometry::{HeadingSource, NoiseProfile, NoiseProfileError, NoiseProfiles, Odometry};
pub use pedestrians::Pedestrian;
pub use robot::{RobotParams, integrate};
pub use simulation::{SimError, SimEvent, SimParams, SimStatus, Simulation, Tick, sim_seed};
