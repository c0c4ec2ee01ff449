//! Figure files: SVG as drawn, or PNG rasterised from the same SVG.
//!
//! The plots of mfnav (`mfnav experiment --plot`, `mfnav bench --plot`) are
//! drawn once, as SVG text; [`save`] writes that text to a `.svg` path, or
//! renders it with resvg to a `.png` path at [`PNG_SCALE`] times its size
//! (a 900-pixel-wide figure becomes 2700 pixels: 300 dpi at 9 inches), its
//! text set in the system's sans-serif fonts. So both formats show the same
//! figure, and a PNG needs no font at build time.

#![forbid(unsafe_code)]

use resvg::tiny_skia;
use resvg::usvg;
use std::path::Path;

/// A figure's file format, from its path's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// `.svg`: the drawing itself, text as SVG `<text>`.
    Svg,
    /// `.png`: the drawing rasterised.
    Png,
}

/// PNG pixels per SVG pixel.
pub const PNG_SCALE: f32 = 3.0;

/// Why a figure could not be written.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// The path ends neither in `.svg` nor in `.png`.
    #[error("{0}: unsupported figure format (use .svg or .png)")]
    Format(String),
    /// No font was found on the system for a PNG's text.
    #[error(
        "{0}: a PNG needs a system font for its text and none was found (install one, e.g. DejaVu or Liberation, or write .svg)"
    )]
    NoFont(String),
    /// The SVG could not be parsed or rendered (a bug in the drawing).
    #[error("{path}: rendering the figure: {message}")]
    Render {
        /// The figure file.
        path: String,
        /// What failed.
        message: String,
    },
    /// The file could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The figure file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
}

/// The format of `path` (by extension, case-insensitive).
pub fn format_of(path: &Path) -> Result<Format, FigureError> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("svg") => Ok(Format::Svg),
        Some("png") => Ok(Format::Png),
        _ => Err(FigureError::Format(path.display().to_string())),
    }
}

/// Writes the SVG document `svg` to `path` as its extension says.
pub fn save(path: &Path, svg: &str) -> Result<(), FigureError> {
    let io = |source| FigureError::Io {
        path: path.display().to_string(),
        source,
    };
    match format_of(path)? {
        Format::Svg => std::fs::write(path, svg).map_err(io),
        Format::Png => {
            let png = rasterise(svg, PNG_SCALE).map_err(|e| match e {
                Raster::NoFont => FigureError::NoFont(path.display().to_string()),
                Raster::Failed(message) => FigureError::Render {
                    path: path.display().to_string(),
                    message,
                },
            })?;
            std::fs::write(path, png).map_err(io)
        }
    }
}

enum Raster {
    NoFont,
    Failed(String),
}

/// The system's fonts, with the generic families pointed at faces that
/// exist (fontdb's defaults are Windows names).
fn system_fonts() -> usvg::fontdb::Database {
    let mut db = usvg::fontdb::Database::new();
    db.load_system_fonts();
    let families: Vec<String> = db
        .faces()
        .filter_map(|f| f.families.first().map(|(name, _)| name.clone()))
        .collect();
    let pick = |wanted: &[&str], fallback: &dyn Fn(&str) -> bool| {
        wanted
            .iter()
            .find(|w| families.iter().any(|f| f == *w))
            .map(|w| w.to_string())
            .or_else(|| families.iter().find(|f| fallback(f)).cloned())
            .or_else(|| families.first().cloned())
    };
    let sans = pick(
        &[
            "DejaVu Sans",
            "Liberation Sans",
            "Noto Sans",
            "Arial",
            "Helvetica",
        ],
        &|f| f.contains("Sans") && !f.contains("Mono"),
    );
    let serif = pick(
        &[
            "DejaVu Serif",
            "Liberation Serif",
            "Noto Serif",
            "Times New Roman",
        ],
        &|f| f.contains("Serif"),
    );
    let mono = pick(
        &[
            "DejaVu Sans Mono",
            "Liberation Mono",
            "Noto Sans Mono",
            "Courier New",
        ],
        &|f| f.contains("Mono"),
    );
    if let Some(f) = sans {
        db.set_sans_serif_family(f);
    }
    if let Some(f) = serif {
        db.set_serif_family(f);
    }
    if let Some(f) = mono {
        db.set_monospace_family(f);
    }
    db
}

/// PNG bytes of `svg` rendered at `scale` on a white background.
fn rasterise(svg: &str, scale: f32) -> Result<Vec<u8>, Raster> {
    let fonts = system_fonts();
    let needs_text = svg.contains("<text");
    if needs_text && fonts.is_empty() {
        return Err(Raster::NoFont);
    }
    let resolver = usvg::FontdbResolver::new(move || fonts);
    let resolvers = usvg::Resolvers {
        font: &resolver,
        ..Default::default()
    };
    let opt = usvg::Options {
        font_family: "sans-serif".into(),
        ..Default::default()
    };
    let tree =
        usvg::Tree::from_str(svg, &opt, &resolvers).map_err(|e| Raster::Failed(e.to_string()))?;
    let size = tree.size();
    let (w, h) = (
        (size.width() * scale).ceil() as u32,
        (size.height() * scale).ceil() as u32,
    );
    let mut pixmap = tiny_skia::Pixmap::new(w, h)
        .ok_or_else(|| Raster::Failed(format!("cannot allocate a {w} x {h} image")))?;
    pixmap.fill(tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        tiny_skia::Transform::from_scale(scale, scale),
        &mut pixmap.as_mut(),
    );
    pixmap
        .encode_png()
        .map_err(|e| Raster::Failed(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    const SVG: &str = r#"<svg xmlns="http://www.w3.org/2000/svg" width="40" height="20">
<rect x="0" y="0" width="20" height="20" fill="rgb(255,0,0)"/></svg>"#;

    #[test]
    fn the_format_comes_from_the_extension() {
        assert_eq!(format_of(Path::new("a/b.SVG")).unwrap(), Format::Svg);
        assert_eq!(format_of(Path::new("b.png")).unwrap(), Format::Png);
        assert!(matches!(
            format_of(Path::new("b.pdf")),
            Err(FigureError::Format(_))
        ));
        assert!(format_of(Path::new("noext")).is_err());
    }

    #[test]
    fn a_png_is_the_svg_at_three_times_its_size() {
        let dir = std::env::temp_dir().join(format!("mfnav-figure-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let png = dir.join("f.png");
        save(&png, SVG).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        // IHDR: width and height, big-endian, at bytes 16..24.
        let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
        let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
        assert_eq!((w, h), (120, 60));
        let svg = dir.join("f.svg");
        save(&svg, SVG).unwrap();
        assert_eq!(std::fs::read_to_string(&svg).unwrap(), SVG);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
