//! Bad documents and storage files give named errors, never a panic or a silent result.

use osim::{OsimError, OsimModel, Storage};

use crate::arm26::data_path;

fn arm26_text() -> String {
    std::fs::read_to_string(data_path("arm26.osim")).expect("arm26.osim")
}

#[test]
fn malformed_documents_are_errors() {
    for text in [
        "",
        "not xml",
        "<OpenSimDocument></OpenSimDocument>",
        "<Other Version=\"30000\"><Model/></Other>",
        "<OpenSimDocument Version=\"30000\"><Model><BodySet><objects/></BodySet></Model></OpenSimDocument>",
        "<!DOCTYPE x [<!ENTITY a \"aaaa\">]><OpenSimDocument Version=\"30000\"/>",
    ] {
        assert!(OsimModel::from_xml(text).is_err(), "{text:?} was accepted");
    }
}

#[test]
fn bad_numbers_and_names_are_named() {
    let base = arm26_text();
    let cases = [
        ("<mass>1.864572</mass>", "<mass>nan</mass>", "mass"),
        ("<mass>1.864572</mass>", "<mass>-1</mass>", "negative mass"),
        (
            "<radius>0.016</radius>",
            "<radius>-0.016</radius>",
            "radius",
        ),
        (
            "<max_isometric_force>798.52</max_isometric_force>",
            "<max_isometric_force>0</max_isometric_force>",
            "max_isometric_force",
        ),
        (
            "<parent_body>r_humerus</parent_body>",
            "<parent_body>nowhere</parent_body>",
            "nowhere",
        ),
        (
            "<wrap_object>TRI</wrap_object>",
            "<wrap_object>TRX</wrap_object>",
            "TRX",
        ),
        (
            "<location> -0.05365 -0.01373 0.14723</location>",
            "<location> -0.05365 1e999 0.14723</location>",
            "location",
        ),
        (
            "<range>0 2.26892803</range>",
            "<range>2.3 0</range>",
            "range",
        ),
    ];
    for (from, to, word) in cases {
        assert!(base.contains(from), "{from} is in arm26.osim");
        let err = OsimModel::from_xml(&base.replacen(from, to, 1))
            .expect_err(to)
            .to_string();
        assert!(err.contains(word), "{to}: the error {err:?} names {word:?}");
    }
}

#[test]
fn unsupported_elements_are_named_not_skipped() {
    let base = arm26_text();
    // A coordinate coupler reading two independent coordinates (one is handled).
    let coupled = base.replacen(
        "<ConstraintSet>\n\t\t\t<objects />",
        "<ConstraintSet><objects><CoordinateCouplerConstraint name=\"c\">\
         <dependent_coordinate_name>r_shoulder_elev</dependent_coordinate_name>\
         <independent_coordinate_names>r_elbow_flex r_elbow_flex</independent_coordinate_names>\
         <coupled_coordinates_function><LinearFunction><coefficients>1 0</coefficients>\
         </LinearFunction></coupled_coordinates_function></CoordinateCouplerConstraint></objects>",
        1,
    );
    assert_ne!(coupled, base);
    let e = OsimModel::from_xml(&coupled)
        .expect_err("coupled")
        .to_string();
    assert!(
        e.contains("unsupported") && e.contains("r_shoulder_elev"),
        "{e}"
    );
    let start = base.find("<Thelen2003Muscle name=\"BRA\">").expect("BRA");
    let end = start
        + base[start..]
            .find("</Thelen2003Muscle>")
            .expect("BRA's end");
    let force = format!(
        "{}<PointActuator name=\"BRA\">{}</PointActuator>{}",
        &base[..start],
        &base[start + "<Thelen2003Muscle name=\"BRA\">".len()..end],
        &base[end + "</Thelen2003Muscle>".len()..]
    );
    match OsimModel::from_xml(&force) {
        Err(OsimError::Unsupported(m)) => assert!(m.contains("PointActuator"), "{m}"),
        other => panic!("a PointActuator was not named: {other:?}"),
    }
    let start = base.find("<WrapCylinder name=\"TRI\">").expect("TRI");
    let end = start + base[start..].find("</WrapCylinder>").expect("TRI's end");
    let wrap = format!(
        "{}<WrapTorus name=\"TRI\">{}</WrapTorus>{}",
        &base[..start],
        &base[start + "<WrapCylinder name=\"TRI\">".len()..end],
        &base[end + "</WrapCylinder>".len()..]
    );
    let e = OsimModel::from_xml(&wrap).expect_err("torus").to_string();
    assert!(e.contains("WrapTorus"), "{e}");
}

#[test]
fn bad_storage_files_are_errors() {
    for text in [
        "",
        "name\nendheader\n",
        "name\nendheader\nx\ta\n0\t1\n",
        "name\nendheader\ntime\ta\n0\t1\n1\n",
        "name\nendheader\ntime\ta\n0\tnan\n",
        "name\nendheader\ntime\ta\n1\t0\n0\t0\n",
    ] {
        assert!(Storage::parse(text).is_err(), "{text:?} was accepted");
    }
    let s = Storage::parse("t\ninDegrees=yes\nendheader\ntime\ta\tb\n0\t1\t2\n0.5\t3\t4\n")
        .expect("storage");
    assert!(s.in_degrees);
    assert_eq!(s.labels, ["a", "b"]);
    assert_eq!(s.value(1, 1), 4.0);
    let again = Storage::parse(&s.to_text()).expect("round trip");
    assert_eq!(again.values, s.values);
    assert_eq!(again.times, s.times);
}
