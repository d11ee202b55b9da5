//! The revised NIOSH lifting equation on published worked examples: first the primary
//! reference's own (Waters, Putz-Anderson & Garg, Applications Manual for the Revised NIOSH
//! Lifting Equation, DHHS (NIOSH) Pub. 94-110, 1994, revised September 2021, chapter 3
//! "Example Problems"), then two secondary ones.
//!
//! The manual works the examples in US customary units and fills its worksheets with the
//! multipliers as its Tables 1-5 print them (two decimals), so they are reproduced with
//! [`Rounding::Worksheet`] to the printed digits; the unrounded formulas
//! ([`Rounding::Exact`]) stay within 2 % of the printed RWL.

use ergonomics::niosh::{
    Coupling, Duration, LiftPoint, LiftResult, LiftTask, Rounding, Units, evaluate,
    evaluate_rounded,
};

/// `x` rounded to `digits` decimals.
fn printed(x: f64, digits: i32) -> f64 {
    let k = 10f64.powi(digits);
    (x * k).round() / k
}

fn us_task(
    load: f64,
    origin: (f64, f64),
    destination: (f64, f64),
    frequency_per_min: f64,
    coupling: Coupling,
) -> LiftTask {
    let p = |(h, v): (f64, f64)| LiftPoint {
        h,
        v,
        asymmetry_deg: 0.0,
    };
    LiftTask {
        load,
        origin: p(origin),
        destination: p(destination),
        frequency_per_min,
        duration: Duration::Short,
        coupling,
        control_at_destination: true,
        units: Units::UsCustomary,
    }
}

/// Checks one worksheet: the multipliers (HM, VM, DM, AM, FM, CM) at origin and destination,
/// the printed RWL (lb, one decimal) and LI (`li_digits` decimals each), and the exact
/// formulas within 2 % of the printed RWL.
fn check_worksheet(
    t: &LiftTask,
    mult: [[f64; 6]; 2],
    rwl: [f64; 2],
    li: [f64; 2],
    li_digits: [i32; 2],
) -> LiftResult {
    let r = evaluate_rounded(t, Rounding::Worksheet).expect("valid task");
    let d = r
        .destination
        .expect("significant control at the destination");
    for (k, m) in [r.origin, d].iter().enumerate() {
        assert_eq!(m.lc, 51.0);
        let got = [m.hm, m.vm, m.dm, m.am, m.fm, m.cm];
        for (g, w) in got.iter().zip(mult[k]) {
            assert!(
                (g - w).abs() < 1e-9,
                "end {k}: multipliers {got:?}, want {:?}",
                mult[k]
            );
        }
        assert_eq!(printed(m.rwl, 1), rwl[k], "end {k}: RWL {}", m.rwl);
        assert_eq!(printed(m.li, li_digits[k]), li[k], "end {k}: LI {}", m.li);
    }
    assert_eq!(r.rwl, r.origin.rwl.min(d.rwl));
    let exact = evaluate(t).expect("valid task");
    let de = exact.destination.expect("destination");
    for (e, w) in [exact.origin.rwl, de.rwl].iter().zip(rwl) {
        assert!(
            (e - w).abs() / w < 0.02,
            "exact RWL {e} against printed {w}"
        );
    }
    r
}

/// Manual, Example 1 "Loading Punch Press Stock" (section 3.2.1, pp. 33-37, worksheet
/// Figure 6): 44 lb, H 23 in at both ends, V 15 in to 63 in (D 48 in), no asymmetry, fewer
/// than 0.2 lifts/min for under an hour, fair coupling, significant control at the
/// destination. Printed: RWL 16.3 lb (origin) and 14.5 lb (destination), LI 2.7 and 3.0.
#[test]
fn manual_example_1_punch_press() {
    let t = us_task(44.0, (23.0, 15.0), (23.0, 63.0), 0.1, Coupling::Fair);
    let r = check_worksheet(
        &t,
        [
            [0.44, 0.89, 0.86, 1.0, 1.0, 0.95],
            [0.44, 0.75, 0.86, 1.0, 1.0, 1.0],
        ],
        [16.3, 14.5],
        [2.7, 3.0],
        [1, 1],
    );
    assert_eq!(r.travel, 48.0);
    // The destination limits the task.
    assert_eq!(printed(r.li, 1), 3.0);
}

/// Manual, Example 1 after the redesign it proposes (section 3.2.1, worksheet Figure 7): the
/// load brought close (H 10 in at the origin, 12 in at the destination), the coupling
/// poor. Printed: RWL 35.1 lb and 24.6 lb, LI 1.3 and 1.8.
#[test]
fn manual_example_1_redesigned() {
    let t = us_task(44.0, (10.0, 15.0), (12.0, 63.0), 0.1, Coupling::Poor);
    check_worksheet(
        &t,
        [
            [1.0, 0.89, 0.86, 1.0, 1.0, 0.90],
            [0.83, 0.75, 0.86, 1.0, 1.0, 0.90],
        ],
        [35.1, 24.6],
        [1.3, 1.8],
        [1, 1],
    );
}

/// Manual, Example 2 "Loading Supply Rolls" (section 3.2.2, pp. 37-41, worksheet Figure 9):
/// 35 lb, H 15 in and V 27 in at the origin, H 20 in and V 10 in at the destination (D 17
/// in), no asymmetry, 0.2 lifts/min for under an hour, poor coupling, significant control
/// at the destination. Printed: RWL 28.0 lb and 18.1 lb, LI 1.25 and 1.9.
#[test]
fn manual_example_2_supply_rolls() {
    let t = us_task(35.0, (15.0, 27.0), (20.0, 10.0), 0.2, Coupling::Poor);
    let r = check_worksheet(
        &t,
        [
            [0.67, 0.98, 0.93, 1.0, 1.0, 0.90],
            [0.50, 0.85, 0.93, 1.0, 1.0, 0.90],
        ],
        [28.0, 18.1],
        [1.25, 1.9],
        [2, 1],
    );
    assert_eq!(r.travel, 17.0);
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// Worked metric example (12 kg load from a 55 cm shelf to 150 cm, H 25 cm, 3 lifts/min for
/// 45 min a day, fair coupling), solved at
/// https://homeworksource.com/p/1089113/compact-12-kg-loads-are-inspected-for-damage-and-lifted-with-1089113 :
/// HM 1, VM 0.94, DM 0.87, AM 1, FM 0.88, CM 0.95, RWL 15.7 kg, LI 0.76.
#[test]
fn shelf_to_shelf_metric() {
    let t = LiftTask {
        load: 12.0,
        origin: LiftPoint {
            h: 25.0,
            v: 55.0,
            asymmetry_deg: 0.0,
        },
        destination: LiftPoint {
            h: 25.0,
            v: 150.0,
            asymmetry_deg: 0.0,
        },
        frequency_per_min: 3.0,
        duration: Duration::Short,
        coupling: Coupling::Fair,
        control_at_destination: false,
        units: Units::Metric,
    };
    let r = evaluate(&t).expect("valid");
    let m = r.origin;
    assert!(close(m.hm, 1.0, 1e-12));
    assert!(close(m.vm, 0.94, 1e-12));
    assert!(close(m.dm, 0.87, 0.005));
    assert!(close(m.am, 1.0, 1e-12));
    assert!(close(m.fm, 0.88, 1e-12));
    assert!(close(m.cm, 0.95, 1e-12));
    assert!(close(r.travel, 95.0, 1e-12));
    assert!(close(r.rwl, 15.7, 0.05), "{}", r.rwl);
    // Published 12 / 15.72 = 0.76; with the unrounded RWL 15.68 it is 0.765.
    assert!(close(r.li, 0.76, 0.01), "{}", r.li);
}

/// US-customary worked example (boxes shifted between conveyors: origin H 20 in, V 6 in,
/// D 16 in, no asymmetry, fair coupling), at
/// https://wizedu.com/questions/203981/according-to-the-niosh-lifting-equation-the-best :
/// HM 0.50, VM 0.82, DM 0.93, AM 1, CM 0.95.
#[test]
fn conveyor_to_conveyor_us_units() {
    let t = LiftTask {
        load: 12.0,
        origin: LiftPoint {
            h: 20.0,
            v: 6.0,
            asymmetry_deg: 0.0,
        },
        destination: LiftPoint {
            h: 16.0,
            v: 22.0,
            asymmetry_deg: 0.0,
        },
        frequency_per_min: 2.4,
        duration: Duration::Long,
        coupling: Coupling::Fair,
        control_at_destination: true,
        units: Units::UsCustomary,
    };
    let r = evaluate(&t).expect("valid");
    let m = r.origin;
    assert_eq!(m.lc, 51.0);
    assert!(close(m.hm, 0.50, 1e-12));
    assert!(close(m.vm, 0.82, 1e-12));
    assert!(close(m.dm, 0.93, 0.005));
    assert!(close(m.am, 1.0, 1e-12));
    assert!(close(m.cm, 0.95, 1e-12));
    // Without FM, as the published sheet: 51 x 0.50 x 0.82 x 0.93 x 0.95 = 18.5 lb.
    let without_fm = m.lc * m.hm * m.vm * m.dm * m.am * m.cm;
    assert!(close(without_fm, 18.4, 0.15), "{without_fm}");
    // Destination (H 16 in, V 22 in): HM 10/16, VM 1 - 0.0075 x 8.
    let d = r.destination.expect("control at destination");
    assert!(close(d.hm, 0.625, 1e-12));
    assert!(close(d.vm, 0.94, 1e-12));
    assert!(r.rwl <= m.rwl && r.rwl <= d.rwl);
}
