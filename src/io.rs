//! File output that never leaves a half-written file behind (the engine's, `stage::io`), and
//! standard output that survives a closed pipe.

use std::io::Write;
use std::path::Path;

use anyhow::Result;

/// Writes `bytes` to `path` atomically: into a temporary file in the same directory, flushed
/// to disk, then renamed over `path`. On any failure the previous file at `path` (if any) is
/// left untouched and the temporary file is removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    Ok(stage::io::write_atomic(path, bytes)?)
}

/// Checks, before any long work, that every output path given can be written (its folder
/// exists and takes a file; [`stage::io::check_writable`]).
pub fn check_outputs(paths: &[Option<&Path>]) -> Result<()> {
    for p in paths.iter().flatten() {
        stage::io::check_writable(p)?;
    }
    Ok(())
}

/// Encodes an 8-bit RGB image (`width x height`, rows top to bottom) as PNG bytes in memory,
/// so that plots can be written with [`write_atomic`].
pub fn encode_rgb_png(rgb: &[u8], width: u32, height: u32) -> Result<Vec<u8>> {
    use anyhow::Context;
    let mut png_bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png_bytes, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().context("encoding the plot")?;
        writer.write_image_data(rgb).context("encoding the plot")?;
    }
    Ok(png_bytes)
}

/// Writes a line to standard output. A closed pipe (`mannequin ... | head`) ends the program
/// quietly with success instead of a panic; other write errors are reported and exit 1.
pub fn out_line(line: std::fmt::Arguments<'_>) {
    let mut stdout = std::io::stdout().lock();
    if let Err(e) = writeln!(stdout, "{line}") {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: cannot write to standard output: {e}");
        std::process::exit(1);
    }
}

/// `println!` through [`out_line`].
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::io::out_line(format_args!($($arg)*))
    };
}
