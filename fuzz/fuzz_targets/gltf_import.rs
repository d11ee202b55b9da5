//! The glTF posture import on any bytes: an error or a posture that its joint nodes show,
//! never a panic.

#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(p) = stage::export::import_posture_bytes(data, std::path::Path::new("fuzz.glb")) {
        assert!(p.q.iter().all(|v| v.is_finite()));
        assert_eq!(p.q.len(), p.model.nv());
    }
});
