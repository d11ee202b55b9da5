//! The OBJ reader on any bytes: an error or welded meshes whose indices are in range, never a
//! panic.

#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut reader = std::io::BufReader::new(data);
    let Ok(objects) = stage::obj::read_obj_objects(&mut reader, std::path::Path::new("fuzz.obj"))
    else {
        return;
    };
    for o in &objects {
        let n = o.positions.len() as u32;
        assert!(o.triangles.iter().flatten().all(|&i| i < n));
        assert!(o.positions.iter().all(|p| p.is_finite()));
    }
});
