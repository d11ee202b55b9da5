//! The integration tests of `optim`, one test binary (one link) for the crate; each module is
//! one subject. (`no_alloc.rs`, whose counting allocator is global to its binary, stays apart.)

mod balance;
mod geometry;
mod grasp;
mod ik;
mod measures;
mod motion;
mod motion_replan;
mod motion_stance;
mod posture_eval;
mod posture_kkt;
mod proptest_posture;
mod scene;
