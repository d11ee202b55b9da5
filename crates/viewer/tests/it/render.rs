//! Offscreen rendering of the default scene on whatever adapter wgpu finds (lavapipe on CI):
//! the avatar covers the centre of the image, the background the top corners, and the image
//! matches the stored golden image within a tolerance.
//!
//! Regenerate the golden image after an intended visual change with
//! `MANNEQUIN_UPDATE_GOLDEN=1 cargo test -p viewer --test render`, and look at it.

use crate::common;

use common::is_skin;
use image::RgbaImage;
use stage::Scene;
use viewer::extract::BACKGROUND;

fn is_background(p: &image::Rgba<u8>) -> bool {
    p.0.iter()
        .zip(BACKGROUND)
        .take(3)
        .all(|(a, b)| (*a as i32 - b as i32).abs() <= 2)
}

#[test]
fn default_scene_avatar_in_the_centre_background_in_the_top_corners() {
    let Some(mut r) = common::headless("default_scene_avatar_in_the_centre") else {
        return;
    };
    let (w, h) = (320u32, 240u32);
    let img = r
        .render_scene(&Scene::default_scene(), w, h)
        .expect("render");
    // Top corners: background.
    for (x0, y0) in [(0, 0), (w - 12, 0)] {
        for y in y0..y0 + 12 {
            for x in x0..x0 + 12 {
                let p = img.get_pixel(x, y);
                assert!(is_background(p), "pixel ({x}, {y}) = {:?}", p.0);
            }
        }
    }
    // Skin pixels: a good share of the image, almost all in the central half, tall.
    let mut skin = 0usize;
    let mut central = 0usize;
    let (mut top, mut bottom) = (h, 0);
    for (x, y, p) in img.enumerate_pixels() {
        if is_skin(p) {
            skin += 1;
            if x >= w / 4 && x < 3 * w / 4 {
                central += 1;
            }
            top = top.min(y);
            bottom = bottom.max(y);
        }
    }
    let total = (w * h) as usize;
    eprintln!(
        "skin pixels {skin} ({:.1}%), central {central}, rows {top}..{bottom}",
        100.0 * skin as f64 / total as f64
    );
    assert!(skin > total / 30, "too few avatar pixels: {skin}");
    assert!(central as f64 > 0.9 * skin as f64, "avatar not centred");
    assert!(
        bottom - top > (h * 6) / 10,
        "avatar spans only rows {top}..{bottom}"
    );
    // The centre pixel column at mid-height crosses the body.
    let mid = (0..w).filter(|&x| is_skin(img.get_pixel(x, h / 2))).count();
    assert!(mid > 5, "no body across the middle row");
}

/// Largest per-channel difference that still counts as the same pixel.
const PIXEL_TOLERANCE: i32 = 48;
/// Largest fraction of pixels allowed to differ beyond the tolerance.
const MAX_DIFFERING_FRACTION: f64 = 0.01;

#[test]
fn default_scene_matches_the_golden_image() {
    let Some(mut r) = common::headless("default_scene_matches_the_golden_image") else {
        return;
    };
    let img = r
        .render_scene(&Scene::default_scene(), 256, 256)
        .expect("render");
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/default_scene.png");
    if std::env::var_os("MANNEQUIN_UPDATE_GOLDEN").is_some() {
        img.save(&path).expect("write golden image");
        eprintln!("updated {}", path.display());
        return;
    }
    let golden: RgbaImage = image::open(&path)
        .unwrap_or_else(|e| {
            panic!(
                "cannot read {} ({e}); create it with MANNEQUIN_UPDATE_GOLDEN=1",
                path.display()
            )
        })
        .to_rgba8();
    assert_eq!(golden.dimensions(), img.dimensions());
    let differing = img
        .pixels()
        .zip(golden.pixels())
        .filter(|(a, b)| {
            a.0.iter()
                .zip(b.0)
                .any(|(x, y)| (*x as i32 - y as i32).abs() > PIXEL_TOLERANCE)
        })
        .count();
    let fraction = differing as f64 / (256.0 * 256.0);
    if fraction > MAX_DIFFERING_FRACTION {
        let out = std::env::temp_dir().join("mannequin_default_scene_actual.png");
        let _ = img.save(&out);
        panic!(
            "{:.2}% of pixels differ from {} by more than {PIXEL_TOLERANCE} (allowed {:.2}%); \
             actual image saved to {}",
            100.0 * fraction,
            path.display(),
            100.0 * MAX_DIFFERING_FRACTION,
            out.display()
        );
    }
    eprintln!(
        "{:.3}% of pixels differ beyond the tolerance",
        100.0 * fraction
    );
}

#[test]
fn layers_change_the_image() {
    let Some(mut r) = common::headless("layers_change_the_image") else {
        return;
    };
    let mut s = Scene::default_scene();
    s.objects.clear();
    let plain = r.render_scene(&s, 160, 160).expect("render");
    s.display.spheres = true;
    s.display.skeleton = true;
    let layered = r.render_scene(&s, 160, 160).expect("render");
    let changed = plain
        .pixels()
        .zip(layered.pixels())
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        changed > 200,
        "spheres and skeleton changed only {changed} pixels"
    );
    s.display.surface = false;
    s.display.spheres = false;
    s.display.skeleton = false;
    s.display.handles = false;
    s.display.grid = false;
    let empty = r.render_scene(&s, 160, 160).expect("render");
    let skin: Vec<_> = empty
        .enumerate_pixels()
        .filter(|(_, _, p)| is_skin(p))
        .map(|(x, y, p)| (x, y, p.0))
        .take(5)
        .collect();
    assert!(skin.is_empty(), "no surface, yet skin pixels: {skin:?}");
}
