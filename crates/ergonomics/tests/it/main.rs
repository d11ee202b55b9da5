//! The integration tests of `ergonomics`, one test binary (one link) for the crate; each module is
//! one subject. (`no_alloc.rs`, whose counting allocator is global to its binary, stays apart.)

mod lumbar_hand_calculation;
mod niosh_examples;
mod reach_envelope;
mod rula_paper;
mod rula_posture;
mod strength_published;
