//! The integration tests of `skeleton`, one test binary (one link) for the crate; each module is
//! one subject. (`no_alloc.rs`, whose counting allocator is global to its binary, stays apart.)

mod body;
mod common;
mod crba;
mod hand_rom;
mod kinematics;
mod lagrangian;
mod rnea;
mod rnea_derivatives;
mod scaling;
mod support;
