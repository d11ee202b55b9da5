//! A posing session's frame allocates nothing once its buffers have their sizes: the warm,
//! time-boxed solve of a hand drag and every analysis of the posture shown (supported static
//! torques, measures, muscle activations, ergonomics, the scene's NIOSH lift, skinning). A
//! counting global allocator checks it; it counts only the allocations of the thread that
//! switched counting on, so the test harness's own threads cannot disturb the count.
#![allow(clippy::unwrap_used)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;

use glam::DVec3;
use stage::{Scene, Session};

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

struct CountingAlloc;

// SAFETY: every call is forwarded unchanged to the system allocator; the counter has no
// effect on the memory handed out.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAlloc = CountingAlloc;

/// Counts the allocations this thread makes while running `f`.
fn allocations_in(f: impl FnOnce()) -> usize {
    let before = COUNT.with(Cell::get);
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    COUNT.with(Cell::get) - before
}

#[test]
fn a_drag_frame_and_its_analyses_allocate_nothing() {
    // Both heels pinned, 6 kg in each hand, a NIOSH lift block: every analysis runs.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/ergonomics/lift-box.json");
    let mut w = Session::from_scene(&Scene::load(&path).unwrap()).unwrap();
    w.set_muscles_shown(true);
    // A generous budget: debug builds are slow, and the frames should end by convergence.
    w.settings.app.frame_budget_us = 1_000_000;
    let hand = w.hot_point_index("r_palm").unwrap();
    let start = w.hot_points[hand].target;
    let step = |w: &mut Session, k: usize| {
        let a = k as f64 * 0.15;
        w.hot_points[hand].target =
            start + 0.04 * DVec3::new(a.cos() - 1.0, a.sin(), 0.3 * a.sin());
        w.solve_posture().unwrap();
    };
    // The first frames build the problem and size the buffers.
    for k in 0..8 {
        step(&mut w, k);
    }
    assert!(w.analyses.muscles.is_some() && w.analyses.assessment.is_some());
    assert!(
        matches!(w.analyses.lift, Some(Ok(_))),
        "{:?}",
        w.analyses.lift
    );
    for k in 8..20 {
        let n = allocations_in(|| step(&mut w, k));
        assert_eq!(n, 0, "frame {k} allocated {n} times");
    }
    let r = w.last_solve.unwrap();
    assert!(r.max_target_residual_m < 1e-3, "{r:?}");
}

#[test]
fn posing_an_imported_model_allocates_nothing() {
    // The OpenSim tab's state change: forward kinematics, every path (wraps included) and
    // static optimization with muscle physiology, at a pose set by hand and at a motion's row.
    let data = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/opensim"));
    let mut pose = stage::opensim_pose::OsimPose::open(&data.join("arm26.osim")).unwrap();
    pose.set_physiology(true).unwrap();
    pose.load_motion(&data.join("arm26_InverseKinematics.mot"), Some(6.0))
        .unwrap();
    // Sized on a first pass over the postures.
    for t in [0.2, 0.5, 0.8] {
        pose.set_time(t);
        pose.update().unwrap();
    }
    pose.set_coordinate(1, 2.0);
    pose.update().unwrap();
    let n = allocations_in(|| {
        for t in [0.2, 0.5, 0.8] {
            pose.set_time(t);
            pose.update().unwrap();
        }
        pose.set_coordinate(1, 2.0);
        pose.update().unwrap();
        pose.set_coordinate(0, 0.4);
        pose.update().unwrap();
    });
    assert_eq!(n, 0, "{n} allocations");
}
