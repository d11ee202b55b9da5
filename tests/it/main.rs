//! The integration tests of `mannequin`, one test binary (one link) for the crate; each module is
//! one subject. (`no_alloc.rs`, whose counting allocator is global to its binary, stays apart.)

mod architecture;
mod cli_avatar;
mod cli_bench;
mod cli_ergo;
mod cli_export;
mod cli_grasp;
mod cli_hostile;
mod cli_kill;
mod cli_model;
mod cli_motion;
mod cli_muscle;
mod cli_render;
mod cli_solve;
mod cli_stress;
mod cli_study;
mod obstacles;
mod one_engine;
mod urdf;
