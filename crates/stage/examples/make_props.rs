//! Writes the props the project ships (`assets/props/*.obj`), built from boxes, cylinders and
//! tori by `stage::props`: `cargo run -p viewer --example make_props [OUT_DIR]`.

use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args_os()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/props"));
    std::fs::create_dir_all(&dir)?;
    for (file, title, model) in stage::props::shipped_props() {
        let path = dir.join(file);
        stage::io::write_atomic(&path, model.to_obj(title).as_bytes())?;
        let triangles: usize = model.parts.iter().map(|(_, m)| m.triangles.len()).sum();
        println!(
            "wrote {} ({} parts, {triangles} triangles)",
            path.display(),
            model.parts.len()
        );
    }
    Ok(())
}
