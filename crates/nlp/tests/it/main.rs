//! The integration tests of `nlp`, one test binary (one link) for the crate; each module is
//! one subject. (`no_alloc.rs`, whose counting allocator is global to its binary, stays apart.)

mod common;
mod proptest_qp;
mod qp;
mod sqp;
