//! RULA scored by the rules in the text of the primary reference, McAtamney & Corlett 1993,
//! "RULA: a survey method for the investigation of work-related upper limb disorders",
//! Applied Ergonomics 24(2) 91-99, read in a copy of its text: Figure 2's neck, trunk and leg
//! posture scores, the muscle use and force scores of stage 2, and stage 3's reading of the
//! grand score (Figure 6). The paper's text names Table A its Table 1, Table B its Table 2 and
//! gives the grand score as Figure 6 (its Table 3 holds the chi-square results of the VDU
//! discomfort study). Those tables are printed as images whose cells were not legible in any
//! copy found, so they are not transcribed here, and the paper scores no example posture
//! with every sub-score.

use ergonomics::rula::{RulaAngles, RulaOptions, force_score, score, table_c};

fn neutral() -> RulaAngles {
    RulaAngles {
        elbow_flexion_deg: 80.0,
        ..Default::default()
    }
}

/// Figure 2, neck: "1 for 0-10 degrees flexion; 2 for 10-20 degrees flexion; 3 for 20 degrees
/// or more flexion; 4 if in extension", each increased by 1 if twisted and by 1 if side
/// bending.
#[test]
fn neck_scores_of_figure_2() {
    let o = RulaOptions::default();
    let neck = |deg: f64, twist: f64, side: f64| {
        score(
            &RulaAngles {
                neck_flexion_deg: deg,
                neck_twist_deg: twist,
                neck_side_bend_deg: side,
                ..neutral()
            },
            0.0,
            &o,
        )
        .neck
    };
    assert_eq!(neck(5.0, 0.0, 0.0), 1);
    assert_eq!(neck(15.0, 0.0, 0.0), 2);
    assert_eq!(neck(35.0, 0.0, 0.0), 3);
    assert_eq!(neck(-20.0, 0.0, 0.0), 4);
    assert_eq!(neck(15.0, 30.0, 0.0), 3);
    assert_eq!(neck(15.0, 30.0, 30.0), 4);
}

/// Figure 2, trunk: "1 when sitting and well supported with a hip-trunk angle of 90 degrees
/// or more; 2 for 0-20 degrees flexion; 3 for 20-60 degrees flexion; 4 for 60 degrees or more
/// flexion", each increased by 1 if twisting and by 1 if side bending.
#[test]
fn trunk_scores_of_figure_2() {
    let standing = RulaOptions::default();
    let trunk = |deg: f64, twist: f64, side: f64, o: &RulaOptions| {
        score(
            &RulaAngles {
                trunk_flexion_deg: deg,
                trunk_twist_deg: twist,
                trunk_side_bend_deg: side,
                ..neutral()
            },
            0.0,
            o,
        )
        .trunk
    };
    let seated = RulaOptions {
        seated_supported: true,
        ..RulaOptions::default()
    };
    assert_eq!(trunk(0.0, 0.0, 0.0, &seated), 1);
    assert_eq!(trunk(12.0, 0.0, 0.0, &standing), 2);
    assert_eq!(trunk(40.0, 0.0, 0.0, &standing), 3);
    assert_eq!(trunk(75.0, 0.0, 0.0, &standing), 4);
    assert_eq!(trunk(40.0, 20.0, 0.0, &standing), 4);
    assert_eq!(trunk(40.0, 20.0, 20.0, &standing), 5);
}

/// Figure 2, legs: "1 if the legs and feet are well supported when seated with weight evenly
/// balanced; 1 if standing with the body weight evenly distributed over both feet ...; 2 if
/// the legs and feet are not supported or the weight is unevenly balanced".
#[test]
fn leg_scores_of_figure_2() {
    let legs = |supported: bool| {
        score(
            &neutral(),
            0.0,
            &RulaOptions {
                legs_supported: supported,
                ..RulaOptions::default()
            },
        )
        .legs
    };
    assert_eq!(legs(true), 1);
    assert_eq!(legs(false), 2);
}

/// Stage 2, force or load: 2 kg to 10 kg static or repeated scores 2; "the score is also 2 if
/// the load is intermittent but more than 10 kg"; over 10 kg static or repeated scores 3, and
/// a load "of any magnitude ... with rapid build-up or a jolting action" scores 3. The muscle
/// use and force scores are added to posture scores A and B to give scores C and D.
#[test]
fn force_and_muscle_scores_of_stage_2() {
    assert_eq!(force_score(6.0, true, false), 2);
    assert_eq!(force_score(15.0, false, false), 2);
    assert_eq!(force_score(15.0, true, false), 3);
    assert_eq!(force_score(0.5, false, true), 3);
    let o = RulaOptions {
        static_or_repeated: true,
        load_static_or_repeated: false,
        ..RulaOptions::default()
    };
    let s = score(&neutral(), 15.0, &o);
    assert_eq!((s.muscle_use, s.force_load), (1, 2));
    assert_eq!(s.score_c, s.posture_a + 3);
    assert_eq!(s.score_d, s.posture_b + 3);
}

/// Stage 3 on Figure 6: "For a grand score of 1 or 2, the working posture would have scored 2
/// or less for both body segment groups A and B, and the scores for muscle use and force
/// would be 0": every cell of Table C with a grand score of 1 or 2 has score C and score D of
/// 2 or less, and the grand scores run from 1 to 7.
#[test]
fn grand_scores_of_figure_6() {
    for c in 1..=8u8 {
        for d in 1..=7u8 {
            let g = table_c(c, d);
            assert!((1..=7).contains(&g));
            if g <= 2 {
                assert!(c <= 2 && d <= 2, "grand {g} at score C {c}, score D {d}");
            }
        }
    }
    assert_eq!(table_c(1, 1), 1);
    assert_eq!(table_c(8, 7), 7);
}
