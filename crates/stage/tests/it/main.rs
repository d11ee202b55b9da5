//! The integration tests of `stage`, one test binary (one link) for the crate; each module is
//! one subject. (`no_alloc.rs`, whose counting allocator is global to its binary, stays apart.)

mod export;
mod opensim_pose;
mod proptest_scenes;
mod rig;
mod skinning;
mod study;
