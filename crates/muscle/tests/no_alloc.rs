//! The per-posture path (forward kinematics, moment arms, static optimization, including the
//! over-capacity relaxation and bad input) must not allocate once set up. A counting global
//! allocator checks it; it counts only the thread that switched counting on.
#![allow(clippy::unwrap_used)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use muscle::{ActivationStatus, MuscleSet, PostureActivations};
use skeleton::Data;
use skeleton::kinematics::forward_kinematics;
use skeleton::rnea::static_torques;
use skeleton::sample_models::human_p50m;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    /// Allocations (and reallocations) this thread made while counting: per thread, so
    /// that tests running side by side (each counting on its own thread) do not see each
    /// other's.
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
fn the_per_posture_solve_does_not_allocate() {
    let model = human_p50m();
    let set = MuscleSet::standard(&model).unwrap();
    let mut pa = PostureActivations::spanning(&model, set).unwrap();
    let mut q = model.zero_posture();
    q[model.dof_index("r_elbow_flexion").unwrap()] = 1.2;
    q[model.dof_index("l_knee_flexion").unwrap()] = 0.5;
    let mut d = Data::new(&model);
    forward_kinematics(&model, &mut d, &q).unwrap();
    let mut tau = vec![0.0; model.nv()];
    static_torques(&model, &mut d, &q, &[], &mut tau).unwrap();
    let elbow = model.dof_index("r_elbow_flexion").unwrap();
    let mut huge = tau.clone();
    huge[elbow] = 1.0e4;
    let mut bad = tau.clone();
    bad[elbow] = f64::NAN;
    // First solves outside the count (nothing is lazily allocated, but be fair).
    pa.solve(&model, &q, &tau).unwrap();
    let mut statuses = [ActivationStatus::InvalidInput; 3];
    let n = allocations_in(|| {
        statuses[0] = pa.solve(&model, &q, &tau).unwrap();
        statuses[1] = pa.solve(&model, &q, &huge).unwrap();
        statuses[2] = pa.solve(&model, &q, &bad).unwrap();
    });
    assert_eq!(statuses[1], ActivationStatus::OverCapacity);
    assert_eq!(statuses[2], ActivationStatus::InvalidInput);
    assert_ne!(statuses[0], ActivationStatus::InvalidInput);
    assert_eq!(n, 0, "{n} allocations in the per-posture path");
    // With muscle physiology (capacities from the path lengths and speeds) too.
    pa.set_physiology(&model, true).unwrap();
    let qd = vec![0.3; model.nv()];
    pa.solve_moving(&model, &q, &qd, &tau).unwrap();
    let n = allocations_in(|| {
        statuses[0] = pa.solve(&model, &q, &tau).unwrap();
        statuses[1] = pa.solve_moving(&model, &q, &qd, &tau).unwrap();
    });
    assert_ne!(statuses[1], ActivationStatus::InvalidInput);
    assert_eq!(
        n, 0,
        "{n} allocations in the per-posture path with physiology"
    );
}
