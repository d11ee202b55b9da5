//! Shared helpers of the GPU tests: find the adapter, say which one runs, and fail when there
//! is none, unless `MANNEQUIN_SKIP_GPU=1` says to skip (the one documented opt-out).

#![allow(dead_code)]

use std::io::Write;

use viewer::HeadlessRenderer;

/// Writes a line straight to the process's stderr, past libtest's output capture, so the
/// adapter shows in CI logs even when the test passes.
pub fn say(line: &str) {
    let _ = writeln!(std::io::stderr(), "{line}");
}

/// Whether `MANNEQUIN_SKIP_GPU=1` asks GPU tests to skip when no adapter is found (without
/// it a missing adapter is a failure).
pub fn skip_gpu() -> bool {
    std::env::var("MANNEQUIN_SKIP_GPU").is_ok_and(|v| v == "1")
}

/// A headless renderer, printing its adapter. `None` (the test then returns early, after
/// saying so) only with `MANNEQUIN_SKIP_GPU=1`; otherwise a missing adapter panics.
pub fn headless(test: &str) -> Option<HeadlessRenderer> {
    match HeadlessRenderer::new() {
        Ok(r) => {
            say(&format!(
                "{test}: wgpu adapter: {} ({}x MSAA)",
                r.adapter_description(),
                r.sample_count()
            ));
            Some(r)
        }
        Err(e) if !skip_gpu() => panic!(
            "{test}: no wgpu adapter: {e}; install mesa-vulkan-drivers libvulkan1 \
             (scripts/setup.sh does), or set MANNEQUIN_SKIP_GPU=1 to skip the GPU tests"
        ),
        Err(e) => {
            say(&format!(
                "{test}: SKIPPED (MANNEQUIN_SKIP_GPU=1), no wgpu adapter: {e}"
            ));
            None
        }
    }
}

/// Pixels of the avatar's skin: warm (red well above green and blue) and not dark.
pub fn is_skin(p: &image::Rgba<u8>) -> bool {
    let [r, g, b, _] = p.0;
    r as i32 - b as i32 > 30 && r as i32 - g as i32 > 10 && r > 70
}

/// The real app in an egui_kittest harness (1100x700 points) on the same wgpu render state
/// as the app, paint callbacks included. `None` (the test then returns early) only where
/// [`headless`] finds no adapter and `MANNEQUIN_SKIP_GPU=1` is set: the adapter is probed
/// first so that the skip happens before egui_kittest would panic.
pub fn app_harness(
    test: &str,
    options: viewer::AppOptions,
) -> Option<egui_kittest::Harness<'static, viewer::MannequinApp>> {
    app_harness_sized(test, options, viewer::egui::Vec2::new(1100.0, 700.0))
}

/// [`app_harness`] with a window of `size` points (a tall one shows the whole side panel
/// without scrolling).
pub fn app_harness_sized(
    test: &str,
    options: viewer::AppOptions,
    size: viewer::egui::Vec2,
) -> Option<egui_kittest::Harness<'static, viewer::MannequinApp>> {
    use egui_kittest::wgpu::{WgpuTestRenderer, create_render_state, default_wgpu_setup};
    headless(test)?;
    let rs = create_render_state(
        default_wgpu_setup(),
        viewer::egui_wgpu::RendererOptions::PREDICTABLE,
    );
    let gpu = viewer::app::install_viewport_renderer(&rs, 1, None);
    say(&format!("{test}: egui_kittest wgpu adapter: {gpu}"));
    let app = viewer::MannequinApp::new(options, Some(gpu)).expect("app");
    Some(
        egui_kittest::Harness::builder()
            .with_size(size)
            .renderer(WgpuTestRenderer::from_render_state(rs))
            .build_ui_state(|ui, app: &mut viewer::MannequinApp| app.ui(ui), app),
    )
}

/// Saves a rendered UI image to the temporary directory as `name` (for a person to look at)
/// and says where.
pub fn save_shot(test: &str, img: &image::RgbaImage, name: &str) {
    let shot = std::env::temp_dir().join(name);
    if img.save(&shot).is_ok() {
        say(&format!("{test}: rendered UI saved to {}", shot.display()));
    }
}

/// A file dropped onto the window, as the windowing integration hands it to egui.
#[derive(Debug)]
pub struct Dropped(pub std::path::PathBuf);

impl viewer::egui::DroppedFile for Dropped {
    fn path(&self) -> &std::path::Path {
        &self.0
    }

    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}
