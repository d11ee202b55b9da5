//! The integration tests of `muscle`, one test binary (one link) for the crate; each module is
//! one subject. (`no_alloc.rs`, whose counting allocator is global to its binary, stays apart.)

#[cfg(feature = "fem")]
mod fem;
#[cfg(feature = "fem")]
mod fem_prediction;
mod geometry;
mod hill;
mod knee;
mod posture;
mod shoulder;
mod static_opt;
mod wrap;
mod wrapped_paths;
