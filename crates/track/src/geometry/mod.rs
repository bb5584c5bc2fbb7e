//! Small geometry the trackers share: rigid motions, their least-squares fits,
//! and the symmetric eigen-solver both need.

mod kabsch;
mod linalg;
mod rigid;

pub use kabsch::{fit_rigid, fit_rigid_weighted};
pub use linalg::{SymmetricEigen, solve_symmetric};
pub use rigid::RigidMotion;
