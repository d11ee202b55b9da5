//! Muscles of the mannequin: musculoskeletal geometry (muscle paths on the model's segments,
//! moment arms from the posture) and static optimization of muscle activations (the founding
//! paper's equation (4)); muscle stress by NURBS finite elements (`nurbs`, `fem`), behind the
//! default-on cargo feature `fem` (without it the crate needs neither faer, pulp nor rayon).
//!
//! Conventions: SI units (N, m, N·m); activations are dimensionless in [0, 1]; the maximum
//! isometric force of a muscle is `F_max = 600 kPa x PCSA` (the founding paper, after Berme et
//! al. 1987). A moment arm is `r = -dL/dq` (tendon excursion), so a muscle of tension `F`
//! adds `r F` to the generalised force of the DOF; torques are those the joints must supply
//! (`skeleton::rnea::static_torques`), and the muscles produce them: `C a = T`.

pub mod error;
#[cfg(feature = "fem")]
pub mod fem;
pub mod geometry;
pub mod hill;
#[cfg(feature = "fem")]
pub mod nurbs;
pub mod path;
pub mod posture;
pub mod static_opt;
pub mod wrap;

pub use error::MuscleError;
pub use geometry::{MomentArms, Muscle, MuscleSet, PathPoint, Side};
pub use path::{CubicSpline, MovingPoint, MusclePath};
pub use posture::PostureActivations;
pub use static_opt::{
    ActivationProblem, ActivationResult, ActivationSolver, ActivationStatus, SPECIFIC_TENSION_PA,
};
