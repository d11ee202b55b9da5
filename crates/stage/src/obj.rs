//! Reading Wavefront OBJ files (with `tobj`) into welded triangle meshes, for OBJ human meshes
//! ([`crate::obj_avatar`]) and OBJ props ([`crate::props`]).
//!
//! `tobj` with [`tobj::GPU_LOAD_OPTIONS`] triangulates every face and gives one index per
//! corner, so a vertex with several texture coordinates appears several times. The loader
//! welds the copies back together (same position bits, same object), which gives shared
//! edges for smooth normals, weight smoothing and closed meshes. Materials are not read.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::Vec3;

use crate::error::StageError;

/// Largest OBJ file read (bytes): 256 MiB, some ten million triangles.
pub const MAX_OBJ_BYTES: u64 = 256 << 20;

/// One object (an `o` or `g` run) of an OBJ file: welded vertices and triangles.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjObject {
    /// Object or group name (empty when the file names none).
    pub name: String,
    /// Vertex positions, in the file's units and axes.
    pub positions: Vec<Vec3>,
    /// Triangles (indices into `positions`), in the file's winding.
    pub triangles: Vec<[u32; 3]>,
}

/// Maps an OBJ loading failure to the engine's error, naming the file.
fn obj_error(path: &Path, reason: impl Into<String>) -> StageError {
    StageError::Obj {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

/// Checks the indices of the face, line and point records before `tobj` sees them: a zero
/// index, a relative (negative) index reaching before the first element of its kind read so
/// far, or an index larger than any file can hold is an error (such indices would overflow
/// `tobj`'s index arithmetic). Other malformed records are left to `tobj`'s own errors.
fn check_indices(text: &[u8]) -> Result<(), String> {
    // Positions, texture coordinates and normals read so far.
    let mut count = [0i64; 3];
    for (n, line) in text.split(|&b| b == b'\n').enumerate() {
        let line = line.trim_ascii_start();
        let mut words = line
            .split(|b| b.is_ascii_whitespace())
            .filter(|w| !w.is_empty());
        let Some(key) = words.next() else { continue };
        match key {
            b"v" => count[0] += 1,
            b"vt" => count[1] += 1,
            b"vn" => count[2] += 1,
            b"f" | b"l" | b"p" => {
                for w in words {
                    for (kind, part) in w.split(|&b| b == b'/').take(3).enumerate() {
                        let Some(i) = std::str::from_utf8(part)
                            .ok()
                            .and_then(|p| p.parse::<i64>().ok())
                        else {
                            continue;
                        };
                        let bad = i == 0
                            || (i < 0 && i.unsigned_abs() > count[kind].unsigned_abs())
                            || i > MAX_OBJ_BYTES as i64;
                        if bad {
                            return Err(format!(
                                "line {}: index {i} refers to no {} (there are {} before it)",
                                n + 1,
                                ["vertex", "texture coordinate", "normal"][kind],
                                count[kind]
                            ));
                        }
                    }
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// Reads every object of an OBJ file. Objects without triangles (lines, points, empty
/// groups) are left out.
///
/// Errors: [`StageError::Obj`] when the file cannot be opened or parsed, has no triangle,
/// or has a non-finite coordinate.
pub fn load_obj_objects(path: &Path) -> Result<Vec<ObjObject>, StageError> {
    let file = std::fs::File::open(path).map_err(|e| obj_error(path, e.to_string()))?;
    let len = file.metadata().map(|m| m.len()).unwrap_or(0);
    if len > MAX_OBJ_BYTES {
        return Err(obj_error(
            path,
            format!("{len} bytes: at most {MAX_OBJ_BYTES} bytes (256 MiB) are read"),
        ));
    }
    read_obj_objects(&mut std::io::BufReader::new(file), path)
}

/// [`load_obj_objects`] of OBJ text read from `reader` (`path` names it in the errors).
pub fn read_obj_objects(
    reader: &mut impl std::io::BufRead,
    path: &Path,
) -> Result<Vec<ObjObject>, StageError> {
    use std::io::Read;
    let mut text = Vec::new();
    reader
        .take(MAX_OBJ_BYTES + 1)
        .read_to_end(&mut text)
        .map_err(|e| obj_error(path, e.to_string()))?;
    if text.len() as u64 > MAX_OBJ_BYTES {
        return Err(obj_error(
            path,
            format!("more than {MAX_OBJ_BYTES} bytes (256 MiB): too large to read"),
        ));
    }
    check_indices(&text).map_err(|e| obj_error(path, e))?;
    // Materials are not needed: every `mtllib` resolves to an empty material list.
    let (models, _) = tobj::load_obj_buf(&mut &text[..], &tobj::GPU_LOAD_OPTIONS, |_| {
        Ok((Vec::new(), Default::default()))
    })
    .map_err(|e| obj_error(path, format!("not a readable OBJ file ({e})")))?;
    let mut out = Vec::with_capacity(models.len());
    for m in models {
        let mesh = &m.mesh;
        if mesh.indices.len() < 3 {
            continue;
        }
        let corners: Vec<Vec3> = mesh
            .positions
            .chunks_exact(3)
            .map(|c| Vec3::new(c[0], c[1], c[2]))
            .collect();
        if corners.iter().any(|p| !p.is_finite()) {
            return Err(obj_error(path, "a vertex coordinate is not finite"));
        }
        let mut index_of: HashMap<[u32; 3], u32> = HashMap::with_capacity(corners.len());
        let mut remap = Vec::with_capacity(corners.len());
        let mut positions = Vec::with_capacity(corners.len());
        for p in &corners {
            let key = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
            let i = *index_of.entry(key).or_insert_with(|| {
                positions.push(*p);
                (positions.len() - 1) as u32
            });
            remap.push(i);
        }
        let mut triangles = Vec::with_capacity(mesh.indices.len() / 3);
        for t in mesh.indices.chunks_exact(3) {
            let get = |k: u32| remap.get(k as usize).copied();
            let (Some(a), Some(b), Some(c)) = (get(t[0]), get(t[1]), get(t[2])) else {
                return Err(obj_error(path, "a face refers to a missing vertex"));
            };
            if a != b && b != c && a != c {
                triangles.push([a, b, c]);
            }
        }
        if !triangles.is_empty() {
            out.push(ObjObject {
                name: m.name,
                positions,
                triangles,
            });
        }
    }
    if out.is_empty() {
        return Err(obj_error(path, "the file has no triangles"));
    }
    Ok(out)
}

/// Merges objects into one welded mesh (vertices at the same position are shared across
/// objects too, as OBJ groups sharing one vertex list are).
pub fn merge_objects<'a>(objects: impl IntoIterator<Item = &'a ObjObject>) -> ObjObject {
    let mut index_of: HashMap<[u32; 3], u32> = HashMap::new();
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    let mut names = Vec::new();
    for o in objects {
        names.push(o.name.clone());
        let remap: Vec<u32> = o
            .positions
            .iter()
            .map(|p| {
                let key = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
                *index_of.entry(key).or_insert_with(|| {
                    positions.push(*p);
                    (positions.len() - 1) as u32
                })
            })
            .collect();
        triangles.extend(o.triangles.iter().map(|t| t.map(|i| remap[i as usize])));
    }
    ObjObject {
        name: names.join("+"),
        positions,
        triangles,
    }
}

/// A relative path taken relative to `base` (the folder of the scene file that names it); an
/// absolute path, or any path without a base (relative to the working folder), as given.
pub fn resolve_path(path: &Path, base: Option<&Path>) -> PathBuf {
    match base {
        Some(b) if path.is_relative() => b.join(path),
        _ => path.to_path_buf(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(name: &str, text: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("mannequin-obj-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn quads_are_triangulated_and_uv_copies_welded() {
        // One quad whose corners carry texture coordinates: tobj splits corners by (v, vt),
        // the loader welds them back to four vertices.
        let p = write(
            "quad.obj",
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0.5\n\
             g a\nf 1/1 2/2 3/3 4/4\ng b\nf 1/5 3/3 4/4\n",
        );
        let objs = load_obj_objects(&p).unwrap();
        assert_eq!(objs.len(), 2);
        assert_eq!(objs[0].triangles.len(), 2);
        assert_eq!(objs[0].positions.len(), 4);
        let all = merge_objects(&objs);
        assert_eq!(all.positions.len(), 4);
        assert_eq!(all.triangles.len(), 3);
    }

    #[test]
    fn indices_that_would_overflow_are_errors() {
        // Relative indices before the first element, zero, and indices no file can hold:
        // errors naming the line, never tobj's overflowing arithmetic (found by fuzzing).
        let read = |t: &str| read_obj_objects(&mut t.as_bytes(), Path::new("t.obj"));
        let ok = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf -3/-1 -2/-1 -1/-1\n";
        assert_eq!(read(ok).unwrap()[0].triangles.len(), 1);
        for bad in [
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/-5 2/1 3/1\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1//-2 2//1 3//1\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/9223372036854775807 2/1 3/1\n",
            "v 0 0 0\nf -4 -1 -1\n",
        ] {
            let e = read(bad).unwrap_err().to_string();
            assert!(e.contains("t.obj") && e.contains("line"), "{e}");
        }
        // The input the fuzzer found.
        let found = include_bytes!(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../fuzz/corpus/obj/crash-tobj-index-overflow"
        ));
        assert!(read_obj_objects(&mut &found[..], Path::new("t.obj")).is_err());
    }

    #[test]
    fn bad_files_are_errors_naming_the_file() {
        let missing = Path::new("/nonexistent/none.obj");
        let e = load_obj_objects(missing).unwrap_err().to_string();
        assert!(e.contains("none.obj"), "{e}");
        let text = write("text.obj", "this is not an obj file\n");
        assert!(load_obj_objects(&text).is_err());
        let lines_only = write("lines.obj", "v 0 0 0\nv 1 0 0\nl 1 2\n");
        let e = load_obj_objects(&lines_only).unwrap_err().to_string();
        assert!(e.contains("no triangles"), "{e}");
        let bad_index = write("index.obj", "v 0 0 0\nv 1 0 0\nf 1 2 7\n");
        assert!(load_obj_objects(&bad_index).is_err());
    }
}
