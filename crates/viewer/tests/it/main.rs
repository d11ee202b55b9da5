//! The integration tests of `viewer`, one test binary (one link) for the crate; each module is
//! one subject. (`no_alloc.rs`, whose counting allocator is global to its binary, stays apart.)

mod common;
mod obj_avatar;
mod render;
mod scene_objects;
mod ui;
mod ui_files;
mod ui_motion;
mod ui_opensim;
mod ui_picking;
mod ui_tools;
