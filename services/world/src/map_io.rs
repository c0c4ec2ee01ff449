//! Loading and saving occupancy grids in the ROS `map_server` format.
//!
//! A map is a YAML file (keys `image`, `resolution`, `origin`, `negate`,
//! `occupied_thresh`, `free_thresh`, optional `mode`) plus an image whose
//! path is relative to the YAML file: 8-bit PGM (binary `P5` or ASCII `P2`,
//! read here), or any other format map_server reads through SDL_image (PNG,
//! JPEG, BMP, GIF, TGA, TIFF, PPM), through the `image` crate. 16-bit
//! images (and 16-bit PGM, which map_server itself refuses) are read too,
//! each channel rounded to 8 bits.
//!
//! Each pixel becomes a value as ROS 1 map_server computes it
//! (`map_server/src/image_loader.cpp`): the average of its channels (in
//! `trinary` mode all of them, the alpha channel included; in `scale` and
//! `raw` modes the colour channels only), `255 - average` when `negate` is
//! set. In `trinary` and `scale` modes, with `occ = (255 - value) / 255`, the
//! cell is occupied (100) when `occ > occupied_thresh`, free (0) when
//! `occ < free_thresh`, and otherwise unknown (`trinary`) or a probability
//! 1..99 (`scale`); in `raw` mode the value itself is the cell (0..100 an
//! occupancy percentage, above 100 unknown). The grid here keeps what a
//! localiser like amcl makes of map_server's cells: 0 is free, 100
//! occupied, anything else unknown. Palette images are read through their
//! palette's colours (SDL_image hands map_server the palette index, which
//! only equals the grey level for grey palettes). Keys that map_server
//! does not know are ignored, as map_server does; a non-zero origin yaw is
//! kept in the grid's origin but warned about, since map_server's users
//! (and the grid's ray casting here) take the map as unrotated.
//!
//! Saving writes what `map_saver` writes: 254 free, 0 occupied, 205 unknown,
//! `negate: 0`, `occupied_thresh: 0.65`, `free_thresh: 0.196`.

use crate::{Cell, OccupancyGrid};
use mfnav_geom::Pose2;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Why a map could not be loaded or saved. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The YAML file is not valid YAML or a value has the wrong type.
    #[error("{path}: invalid map YAML: {message}")]
    Yaml {
        /// The YAML file.
        path: PathBuf,
        /// The parser's message (with line and column when known).
        message: String,
    },
    /// A required key is missing from the YAML file.
    #[error("{path}: missing key `{key}`")]
    MissingKey {
        /// The YAML file.
        path: PathBuf,
        /// The missing key.
        key: &'static str,
    },
    /// A key has a value that is not allowed.
    #[error("{path}: bad value for `{key}`: {reason}")]
    BadValue {
        /// The YAML file.
        path: PathBuf,
        /// The key.
        key: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// `resolution` is not a finite positive number.
    #[error("{path}: bad resolution {value} (must be finite and > 0)")]
    BadResolution {
        /// The YAML file.
        path: PathBuf,
        /// The value found.
        value: f64,
    },
    /// The thresholds are outside `[0, 1]` or `free_thresh > occupied_thresh`.
    #[error(
        "{path}: bad thresholds free_thresh={free} occupied_thresh={occupied} (need 0 <= free <= occupied <= 1)"
    )]
    BadThresholds {
        /// The YAML file.
        path: PathBuf,
        /// `free_thresh`.
        free: f64,
        /// `occupied_thresh`.
        occupied: f64,
    },
    /// The image named by the YAML file does not exist.
    #[error("{yaml}: image not found: {image}")]
    ImageNotFound {
        /// The YAML file.
        yaml: PathBuf,
        /// The resolved image path.
        image: PathBuf,
    },
    /// The image cannot be decoded, is too large, or its size does not
    /// match its data.
    #[error("{path}: bad image: {reason}")]
    BadImage {
        /// The image file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

/// The raw YAML keys; every field optional so a missing key gets its own error.
#[derive(Deserialize)]
struct MapYaml {
    image: Option<String>,
    resolution: Option<f64>,
    origin: Option<Vec<f64>>,
    negate: Option<serde_yaml_ng::Value>,
    occupied_thresh: Option<f64>,
    free_thresh: Option<f64>,
    mode: Option<String>,
}

#[derive(Clone, Copy)]
enum Mode {
    Trinary,
    Scale,
    Raw,
}

/// Largest map read, in cells (2^28: a 16384 x 16384 image, 820 m square at
/// 5 cm). The estimator keeps several floats per cell; a header that
/// announces more is refused before anything is allocated.
pub const MAX_MAP_CELLS: usize = 1 << 28;

/// What the YAML file says, checked.
struct MapMeta {
    image: PathBuf,
    resolution: f64,
    origin: Pose2,
    negate: bool,
    occupied: f64,
    free: f64,
    mode: Mode,
}

/// Loads a map from a map_server YAML file (and the image it names).
pub fn load_map(yaml_path: impl AsRef<Path>) -> Result<OccupancyGrid, MapError> {
    let path = yaml_path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| MapError::Io {
        path: path.to_owned(),
        source,
    })?;
    let meta = parse_meta(&text, path)?;
    let bytes = match std::fs::read(&meta.image) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(MapError::ImageNotFound {
                yaml: path.to_owned(),
                image: meta.image,
            });
        }
        Err(source) => {
            return Err(MapError::Io {
                path: meta.image,
                source,
            });
        }
    };
    grid_from_bytes(&meta, &bytes)
}

/// The image file a map_server YAML file names, resolved as [`load_map`]
/// resolves it (relative to the YAML file's directory).
pub fn map_image_path(yaml_path: impl AsRef<Path>) -> Result<PathBuf, MapError> {
    let path = yaml_path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| MapError::Io {
        path: path.to_owned(),
        source,
    })?;
    Ok(parse_meta(&text, path)?.image)
}

/// A map from the text of its YAML file and the bytes of its image, without
/// touching the file system (`yaml_path` names the YAML in errors and places
/// the image, which must be what `image` names).
pub fn map_from_parts(
    yaml_text: &str,
    yaml_path: &Path,
    image: &[u8],
) -> Result<OccupancyGrid, MapError> {
    grid_from_bytes(&parse_meta(yaml_text, yaml_path)?, image)
}

fn grid_from_bytes(meta: &MapMeta, bytes: &[u8]) -> Result<OccupancyGrid, MapError> {
    let raster = decode_image(bytes, &meta.image).map_err(|reason| MapError::BadImage {
        path: meta.image.clone(),
        reason,
    })?;
    if meta.origin.yaw != 0.0 {
        tracing::warn!(
            image = %meta.image.display(),
            yaw = meta.origin.yaw,
            "the map's origin has a yaw; map_server's users take maps as unrotated, \
             and so does this grid's ray casting"
        );
    }
    Ok(grid_from_image(&raster, meta))
}

/// An image as map_server sees it: 8-bit channels, interleaved.
struct Raster {
    width: usize,
    height: usize,
    /// 1 (grey), 3 (RGB) or 4 (RGBA).
    channels: usize,
    data: Vec<u8>,
}

impl Raster {
    /// map_server's value of pixel `i` before `negate`: the mean of its
    /// channels, the alpha channel included when `with_alpha`.
    fn average(&self, i: usize, with_alpha: bool) -> f64 {
        let n = if self.channels == 4 && !with_alpha {
            3
        } else {
            self.channels
        };
        let px = &self.data[i * self.channels..i * self.channels + n];
        px.iter().map(|&v| f64::from(v)).sum::<f64>() / n as f64
    }
}

/// Decodes a map image: 8-bit PGM here, everything else with `image`, its
/// format from its first bytes or else from its file name (TGA has no
/// signature).
fn decode_image(bytes: &[u8], path: &Path) -> Result<Raster, String> {
    if bytes.starts_with(b"P5") || bytes.starts_with(b"P2") {
        // None: a 16-bit PGM, which the `image` crate reads.
        if let Some(pgm) = parse_pgm(bytes)? {
            return Ok(Raster {
                width: pgm.width,
                height: pgm.height,
                channels: 1,
                data: pgm.pixels,
            });
        }
    }
    let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| e.to_string())?;
    if reader.format().is_none()
        && let Ok(format) = image::ImageFormat::from_path(path)
    {
        reader.set_format(format);
    }
    if reader.format().is_none() {
        return Err(
            "not an image map_server reads (PGM, PNG, JPEG, BMP, GIF, TGA, TIFF, PPM)".into(),
        );
    }
    let mut limits = image::Limits::default();
    let side = u32::try_from(1usize << 14).unwrap_or(u32::MAX);
    limits.max_image_width = Some(side);
    limits.max_image_height = Some(side);
    limits.max_alloc = Some((MAX_MAP_CELLS as u64) * 8);
    reader.limits(limits);
    let img = reader.decode().map_err(|e| e.to_string())?;
    let (width, height) = (img.width() as usize, img.height() as usize);
    if width == 0 || height == 0 {
        return Err(format!("empty image {width} x {height}"));
    }
    let color = img.color();
    let (channels, data) = match (color.has_color(), color.has_alpha()) {
        (false, false) => (1, img.into_luma8().into_raw()),
        // Grey with alpha comes to map_server as RGBA (SDL_image).
        (_, true) => (4, img.into_rgba8().into_raw()),
        (true, false) => (3, img.into_rgb8().into_raw()),
    };
    Ok(Raster {
        width,
        height,
        channels,
        data,
    })
}

/// Checks the text of a YAML file.
fn parse_meta(text: &str, path: &Path) -> Result<MapMeta, MapError> {
    let raw: MapYaml = serde_yaml_ng::from_str(text).map_err(|e| MapError::Yaml {
        path: path.to_owned(),
        message: e.to_string(),
    })?;
    let missing = |key| MapError::MissingKey {
        path: path.to_owned(),
        key,
    };
    let bad = |key, reason| MapError::BadValue {
        path: path.to_owned(),
        key,
        reason,
    };
    let image = raw.image.ok_or_else(|| missing("image"))?;
    let resolution = raw.resolution.ok_or_else(|| missing("resolution"))?;
    let origin = raw.origin.ok_or_else(|| missing("origin"))?;
    let negate = raw.negate.ok_or_else(|| missing("negate"))?;
    let occupied = raw
        .occupied_thresh
        .ok_or_else(|| missing("occupied_thresh"))?;
    let free = raw.free_thresh.ok_or_else(|| missing("free_thresh"))?;
    if !(resolution.is_finite() && resolution > 0.0) {
        return Err(MapError::BadResolution {
            path: path.to_owned(),
            value: resolution,
        });
    }
    if origin.len() != 3 || origin.iter().any(|v| !v.is_finite()) {
        return Err(bad(
            "origin",
            format!("expected [x, y, yaw] of finite numbers, got {origin:?}"),
        ));
    }
    let negate = match (negate.as_i64(), negate.as_bool()) {
        (Some(0), _) | (_, Some(false)) => false,
        (Some(1), _) | (_, Some(true)) => true,
        _ => {
            let n = serde_yaml_ng::to_string(&negate).unwrap_or_default();
            return Err(bad("negate", format!("expected 0 or 1, got {}", n.trim())));
        }
    };
    if !(free.is_finite()
        && occupied.is_finite()
        && (0.0..=1.0).contains(&free)
        && (0.0..=1.0).contains(&occupied)
        && free <= occupied)
    {
        return Err(MapError::BadThresholds {
            path: path.to_owned(),
            free,
            occupied,
        });
    }
    let mode = match raw.mode.as_deref() {
        None | Some("trinary") => Mode::Trinary,
        Some("scale") => Mode::Scale,
        Some("raw") => Mode::Raw,
        Some(other) => {
            return Err(bad(
                "mode",
                format!("expected trinary, scale or raw, got `{other}`"),
            ));
        }
    };
    Ok(MapMeta {
        image: path.parent().unwrap_or(Path::new("")).join(&image),
        resolution,
        origin: Pose2::new(origin[0], origin[1], origin[2]),
        negate,
        occupied,
        free,
        mode,
    })
}

/// The grid of an image: map_server's cell values (see the module
/// documentation), read as a localiser does.
fn grid_from_image(img: &Raster, meta: &MapMeta) -> OccupancyGrid {
    let mut grid = OccupancyGrid::new(
        img.width,
        img.height,
        meta.resolution,
        meta.origin,
        Cell::Unknown,
    );
    let (free, occupied) = (meta.free, meta.occupied);
    let with_alpha = matches!(meta.mode, Mode::Trinary);
    for img_row in 0..img.height {
        // The image's first row is the top of the map; grid row 0 is the bottom.
        let row = img.height - 1 - img_row;
        for col in 0..img.width {
            let mut value = img.average(img_row * img.width + col, with_alpha);
            if meta.negate {
                value = 255.0 - value;
            }
            let cell = match meta.mode {
                Mode::Trinary | Mode::Scale => {
                    let occ = (255.0 - value) / 255.0;
                    if occ > occupied {
                        Cell::Occupied
                    } else if occ < free {
                        Cell::Free
                    } else {
                        // Unknown (trinary), or a probability 1..99 (scale).
                        Cell::Unknown
                    }
                }
                // map_server stores the value truncated to a byte.
                Mode::Raw => match value as u8 {
                    0 => Cell::Free,
                    100 => Cell::Occupied,
                    _ => Cell::Unknown,
                },
            };
            grid.cells[row * img.width + col] = cell;
        }
    }
    grid
}

/// Saves `grid` as `yaml_path` plus a PGM (P5) image beside it with the same
/// stem (`map.yaml` -> `map.pgm`), as `map_saver` does.
pub fn save_map(grid: &OccupancyGrid, yaml_path: impl AsRef<Path>) -> Result<(), MapError> {
    let path = yaml_path.as_ref();
    if !(grid.resolution.is_finite() && grid.resolution > 0.0) {
        return Err(MapError::BadResolution {
            path: path.to_owned(),
            value: grid.resolution,
        });
    }
    if grid.cells.len() != grid.width * grid.height {
        return Err(MapError::BadImage {
            path: path.to_owned(),
            reason: format!(
                "grid has {} cells, expected {} x {}",
                grid.cells.len(),
                grid.width,
                grid.height
            ),
        });
    }
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "map".to_owned());
    let image_name = format!("{stem}.pgm");
    let image_path = path.parent().unwrap_or(Path::new("")).join(&image_name);
    let mut data = format!(
        "P5\n# CREATOR: mfnav-world save_map\n{} {}\n255\n",
        grid.width, grid.height
    )
    .into_bytes();
    data.reserve(grid.width * grid.height);
    for img_row in 0..grid.height {
        let row = grid.height - 1 - img_row;
        data.extend(
            grid.cells[row * grid.width..(row + 1) * grid.width]
                .iter()
                .map(|c| match c {
                    Cell::Free => 254u8,
                    Cell::Occupied => 0,
                    Cell::Unknown => 205,
                }),
        );
    }
    std::fs::write(&image_path, data).map_err(|source| MapError::Io {
        path: image_path.clone(),
        source,
    })?;
    let o = grid.origin;
    let yaml = format!(
        "image: {image_name}\nmode: trinary\nresolution: {}\norigin: [{}, {}, {}]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
        grid.resolution, o.x, o.y, o.yaw
    );
    std::fs::write(path, yaml).map_err(|source| MapError::Io {
        path: path.to_owned(),
        source,
    })
}

struct Pgm {
    width: usize,
    height: usize,
    pixels: Vec<u8>,
}

/// Parses an 8-bit PGM (P5 binary or P2 ASCII). Pixels are scaled to 0..=255
/// when `maxval` is below 255. `Ok(None)`: a valid header with more than 8
/// bits per pixel, left to the `image` crate.
fn parse_pgm(bytes: &[u8]) -> Result<Option<Pgm>, String> {
    let mut pos = 0usize;
    // Reads the next whitespace-separated header token, skipping `#` comments.
    let token = |pos: &mut usize| -> Option<String> {
        loop {
            while *pos < bytes.len() && bytes[*pos].is_ascii_whitespace() {
                *pos += 1;
            }
            if *pos < bytes.len() && bytes[*pos] == b'#' {
                while *pos < bytes.len() && bytes[*pos] != b'\n' {
                    *pos += 1;
                }
                continue;
            }
            break;
        }
        let start = *pos;
        while *pos < bytes.len() && !bytes[*pos].is_ascii_whitespace() && bytes[*pos] != b'#' {
            *pos += 1;
        }
        (*pos > start).then(|| String::from_utf8_lossy(&bytes[start..*pos]).into_owned())
    };
    let magic = token(&mut pos).ok_or("empty file")?;
    let binary = match magic.as_str() {
        "P5" => true,
        "P2" => false,
        m => return Err(format!("not a PGM (magic `{m}`, expected P5 or P2)")),
    };
    let number = |what: &str, pos: &mut usize| -> Result<usize, String> {
        let t = token(pos).ok_or_else(|| format!("truncated header: missing {what}"))?;
        t.parse::<usize>()
            .map_err(|_| format!("bad {what} `{t}` in header"))
    };
    let width = number("width", &mut pos)?;
    let height = number("height", &mut pos)?;
    let maxval = number("maxval", &mut pos)?;
    if width == 0 || height == 0 {
        return Err(format!("empty image {width} x {height}"));
    }
    if maxval == 0 || maxval > 65535 {
        return Err(format!("maxval {maxval}: must be 1..=65535"));
    }
    if maxval > 255 {
        return Ok(None);
    }
    let n = width
        .checked_mul(height)
        .filter(|&n| n <= MAX_MAP_CELLS)
        .ok_or_else(|| {
            format!("image size {width} x {height} is larger than the {MAX_MAP_CELLS} cells a map may have")
        })?;
    // Every pixel needs a byte (binary) or a digit and a separator (ASCII):
    // a header that announces more than the file holds is refused before
    // the raster is allocated.
    let needed = if binary {
        n
    } else {
        n.saturating_mul(2).saturating_sub(1)
    };
    if bytes.len().saturating_sub(pos) < needed {
        return Err(format!(
            "truncated raster: {} bytes after the header for {width} x {height} = {n} pixels",
            bytes.len().saturating_sub(pos)
        ));
    }
    let scale = |v: usize| -> u8 { ((v.min(maxval) * 255 + maxval / 2) / maxval) as u8 };
    let mut pixels = Vec::with_capacity(n);
    if binary {
        // Exactly one whitespace byte separates maxval from the raster.
        pos += 1;
        let data = bytes.get(pos..).unwrap_or(&[]);
        if data.len() < n {
            return Err(format!(
                "truncated raster: {} bytes for {width} x {height} = {n} pixels",
                data.len()
            ));
        }
        if data.len() > n {
            return Err(format!(
                "raster has {} bytes, header says {width} x {height} = {n}",
                data.len()
            ));
        }
        pixels.extend(data.iter().map(|&b| scale(b as usize)));
    } else {
        for i in 0..n {
            let v = number("pixel", &mut pos).map_err(|e| {
                format!("{e} (pixel {i} of {width} x {height} = {n}: truncated or wrong size)")
            })?;
            if v > maxval {
                return Err(format!("pixel {i} value {v} above maxval {maxval}"));
            }
            pixels.push(scale(v));
        }
        if token(&mut pos).is_some() {
            return Err(format!(
                "more than {width} x {height} = {n} pixels: wrong size"
            ));
        }
    }
    Ok(Some(Pgm {
        width,
        height,
        pixels,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmpdir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("mfnav-world-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn sample_grid() -> OccupancyGrid {
        let mut g = OccupancyGrid::new(7, 5, 0.05, Pose2::new(-1.25, 2.5, 0.0), Cell::Free);
        for c in 0..7 {
            g.set(c, 0, Cell::Occupied);
        }
        g.set(3, 4, Cell::Unknown);
        g.set(6, 2, Cell::Occupied);
        g
    }

    const GOOD: &str = "image: m.pgm\nresolution: 0.1\norigin: [1.0, -2.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";

    fn write(dir: &Path, yaml: &str, pgm: &[u8]) -> PathBuf {
        std::fs::write(dir.join("m.pgm"), pgm).unwrap();
        let p = dir.join("m.yaml");
        std::fs::write(&p, yaml).unwrap();
        p
    }

    #[test]
    fn round_trip_load_save_load_is_equal() {
        let dir = tmpdir("rt");
        let g = sample_grid();
        save_map(&g, dir.join("map.yaml")).unwrap();
        let a = load_map(dir.join("map.yaml")).unwrap();
        assert_eq!(a, g);
        save_map(&a, dir.join("again.yaml")).unwrap();
        assert_eq!(load_map(dir.join("again.yaml")).unwrap(), a);
        assert!(dir.join("again.pgm").exists());
        // The image a YAML names, resolved beside it, as the loader reads it.
        assert_eq!(
            map_image_path(dir.join("again.yaml")).unwrap(),
            dir.join("again.pgm")
        );
    }

    #[test]
    fn reads_p2_with_comments_bottom_row_first_and_negate() {
        let dir = tmpdir("p2");
        // Top image row: occupied, free; bottom: unknown, free.
        let p = write(&dir, GOOD, b"P2\n# comment\n2 2\n255\n0 254\n205 255\n");
        let g = load_map(&p).unwrap();
        assert_eq!(g.get(0, 1), Cell::Occupied);
        assert_eq!(g.get(1, 1), Cell::Free);
        assert_eq!(g.get(0, 0), Cell::Unknown);
        assert_eq!(g.get(1, 0), Cell::Free);
        assert_eq!(g.origin, Pose2::new(1.0, -2.0, 0.0));
        let neg = GOOD.replace("negate: 0", "negate: 1");
        let p = write(&dir, &neg, b"P2\n2 2\n255\n0 254\n205 255\n");
        let g = load_map(&p).unwrap();
        assert_eq!(g.get(0, 1), Cell::Free);
        assert_eq!(g.get(1, 1), Cell::Occupied);
    }

    #[test]
    fn scale_and_raw_modes_are_thresholded() {
        let dir = tmpdir("modes");
        let y = format!("{GOOD}mode: scale\n");
        let p = write(&dir, &y, b"P5\n3 1\n255\n\x00\x80\xfe");
        let g = load_map(&p).unwrap();
        assert_eq!(g.cells, vec![Cell::Occupied, Cell::Unknown, Cell::Free]);
        // Raw: the value is map_server's cell: 0 free, 100 occupied, and a
        // probability in between (or above 100) neither.
        let y = format!("{GOOD}mode: raw\n");
        let p = write(&dir, &y, b"P5\n5 1\n255\n\x00\x64\xff\x01\x63");
        let g = load_map(&p).unwrap();
        assert_eq!(
            g.cells,
            vec![
                Cell::Free,
                Cell::Occupied,
                Cell::Unknown,
                Cell::Unknown,
                Cell::Unknown
            ]
        );
        // ... after `negate`, as map_server applies it first.
        let y = format!("{}mode: raw\n", GOOD.replace("negate: 0", "negate: 1"));
        let p = write(&dir, &y, b"P5\n2 1\n255\n\xff\x9b");
        assert_eq!(
            load_map(&p).unwrap().cells,
            vec![Cell::Free, Cell::Occupied]
        );
        let y = format!("{GOOD}mode: fancy\n");
        let p = write(&dir, &y, b"P5\n3 1\n255\n\x00\x64\xff");
        assert!(matches!(
            load_map(&p),
            Err(MapError::BadValue { key: "mode", .. })
        ));
    }

    #[test]
    fn every_missing_key_is_named() {
        let dir = tmpdir("missing");
        for key in [
            "image",
            "resolution",
            "origin",
            "negate",
            "occupied_thresh",
            "free_thresh",
        ] {
            let y: String = GOOD
                .lines()
                .filter(|l| !l.starts_with(&format!("{key}:")))
                .map(|l| format!("{l}\n"))
                .collect();
            let p = write(&dir, &y, b"P5\n1 1\n255\n\x00");
            match load_map(&p) {
                Err(e @ MapError::MissingKey { key: k, .. }) => {
                    assert_eq!(k, key);
                    let msg = e.to_string();
                    assert!(msg.contains("m.yaml") && msg.contains(key), "{msg}");
                }
                other => panic!("{key}: {other:?}"),
            }
        }
    }

    #[test]
    fn bad_resolution_thresholds_origin_negate_are_errors() {
        let dir = tmpdir("bad");
        let px = b"P5\n1 1\n255\n\x00";
        for r in ["0.0", "-0.05", ".nan", ".inf"] {
            let p = write(
                &dir,
                &GOOD.replace("resolution: 0.1", &format!("resolution: {r}")),
                px,
            );
            assert!(
                matches!(load_map(&p), Err(MapError::BadResolution { .. })),
                "{r}"
            );
        }
        let p = write(
            &dir,
            &GOOD.replace("free_thresh: 0.196", "free_thresh: 0.9"),
            px,
        );
        assert!(matches!(load_map(&p), Err(MapError::BadThresholds { .. })));
        let p = write(
            &dir,
            &GOOD.replace("occupied_thresh: 0.65", "occupied_thresh: 1.5"),
            px,
        );
        assert!(matches!(load_map(&p), Err(MapError::BadThresholds { .. })));
        let p = write(&dir, &GOOD.replace("[1.0, -2.0, 0.0]", "[1.0, -2.0]"), px);
        assert!(matches!(
            load_map(&p),
            Err(MapError::BadValue { key: "origin", .. })
        ));
        let p = write(&dir, &GOOD.replace("negate: 0", "negate: 2"), px);
        assert!(matches!(
            load_map(&p),
            Err(MapError::BadValue { key: "negate", .. })
        ));
        let p = write(
            &dir,
            &GOOD.replace("resolution: 0.1", "resolution: fine"),
            px,
        );
        let e = load_map(&p).unwrap_err();
        assert!(matches!(e, MapError::Yaml { .. }), "{e}");
        assert!(e.to_string().contains("line"), "{e}");
    }

    #[test]
    fn image_errors_are_named() {
        let dir = tmpdir("img");
        let p = dir.join("m.yaml");
        std::fs::write(&p, GOOD.replace("m.pgm", "nope.pgm")).unwrap();
        let e = load_map(&p).unwrap_err();
        assert!(matches!(e, MapError::ImageNotFound { .. }));
        assert!(e.to_string().contains("nope.pgm"));
        for (bytes, what) in [
            (&b"P5\n2 2\n255\n\x00\x00\x00"[..], "truncated"),
            (&b"P5\n2 2\n255\n\x00\x00\x00\x00\x00"[..], "header says"),
            (&b"P2\n2 2\n255\n0 0 0\n"[..], "truncated"),
            (&b"P2\n2 1\n255\n0 0 0\n"[..], "wrong size"),
            (&b"P5\n2 2\n70000\n"[..], "maxval"),
            (&b"GIF89a\x02"[..], "Gif"),
            // Named .pgm: read as the PNM its name says, which it is not.
            (&b"\x01\x02 not an image"[..], "PNM"),
            (&b"P5\n2\n"[..], "missing height"),
        ] {
            let p = write(&dir, GOOD, bytes);
            let e = load_map(&p).unwrap_err();
            let msg = e.to_string();
            assert!(matches!(e, MapError::BadImage { .. }), "{msg}");
            assert!(msg.contains(what) && msg.contains("m.pgm"), "{msg}");
        }
    }

    /// `GOOD` with its image named `name`, and the image written there.
    fn write_image(dir: &Path, yaml: &str, name: &str, bytes: &[u8]) -> PathBuf {
        std::fs::write(dir.join(name), bytes).unwrap();
        let p = dir.join(format!("{name}.yaml"));
        std::fs::write(&p, yaml.replace("m.pgm", name)).unwrap();
        p
    }

    fn encode(img: image::DynamicImage, format: image::ImageFormat) -> Vec<u8> {
        let mut out = std::io::Cursor::new(Vec::new());
        img.write_to(&mut out, format).unwrap();
        out.into_inner()
    }

    #[test]
    fn png_and_bmp_give_the_grid_of_the_pgm() {
        let dir = tmpdir("formats");
        // A map with every kind of pixel, grey levels across the thresholds.
        let (w, h) = (16u32, 9u32);
        let grey: Vec<u8> = (0..w * h).map(|i| (i * 37 % 256) as u8).collect();
        let mut pgm = format!("P5\n{w} {h}\n255\n").into_bytes();
        pgm.extend(&grey);
        let want = load_map(write(&dir, GOOD, &pgm)).unwrap();
        assert!(want.cells.contains(&Cell::Unknown) && want.cells.contains(&Cell::Free));
        let luma = image::GrayImage::from_raw(w, h, grey.clone()).unwrap();
        for (name, format) in [
            ("m.png", image::ImageFormat::Png),
            ("m.bmp", image::ImageFormat::Bmp),
            ("m.tif", image::ImageFormat::Tiff),
            // No signature: found by its name.
            ("m.tga", image::ImageFormat::Tga),
        ] {
            let bytes = encode(image::DynamicImage::ImageLuma8(luma.clone()), format);
            let got = load_map(write_image(&dir, GOOD, name, &bytes)).unwrap();
            assert_eq!(got, want, "{name}");
        }
        // The same grey as RGB: three equal channels average to it.
        let rgb = image::DynamicImage::ImageLuma8(luma).into_rgb8();
        let bytes = encode(image::DynamicImage::ImageRgb8(rgb), image::ImageFormat::Png);
        assert_eq!(
            load_map(write_image(&dir, GOOD, "rgb.png", &bytes)).unwrap(),
            want
        );
        // 16-bit PGM (big-endian samples): black and white.
        let wide = b"P5\n2 1\n65535\n\x00\x00\xff\xff";
        let g = load_map(write_image(&dir, GOOD, "w.pgm", wide)).unwrap();
        assert_eq!(g.cells, vec![Cell::Occupied, Cell::Free]);
    }

    #[test]
    fn an_unknown_image_is_named() {
        let dir = tmpdir("unknown");
        let e = load_map(write_image(&dir, GOOD, "m.xyz", b"\x01\x02 junk")).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("m.xyz") && msg.contains("not an image"),
            "{msg}"
        );
    }

    #[test]
    fn colour_is_averaged_and_alpha_counts_in_trinary_only() {
        let dir = tmpdir("colour");
        let px: [[u8; 4]; 4] = [
            [255, 0, 0, 255],     // mean 85 (alpha out), 127 (in)
            [200, 250, 255, 255], // mean 235 or 240: free
            [255, 255, 255, 0],   // transparent white: 255 or 191
            [0, 0, 0, 255],       // black: 0 or 64
        ];
        let rgba = image::RgbaImage::from_raw(4, 1, px.concat()).unwrap();
        let bytes = encode(
            image::DynamicImage::ImageRgba8(rgba),
            image::ImageFormat::Png,
        );
        // Trinary: the alpha channel is averaged in (as map_server does):
        // occ = (255 - mean) / 255 = 0.50, 0.06, 0.25, 0.75.
        let g = load_map(write_image(&dir, GOOD, "c.png", &bytes)).unwrap();
        assert_eq!(
            g.cells,
            vec![Cell::Unknown, Cell::Free, Cell::Unknown, Cell::Occupied]
        );
        // Scale: colour channels only: occ = 0.67, 0.08, 0.0, 1.0.
        let scale = format!("{GOOD}mode: scale\n");
        let g = load_map(write_image(&dir, &scale, "c.png", &bytes)).unwrap();
        assert_eq!(
            g.cells,
            vec![Cell::Occupied, Cell::Free, Cell::Free, Cell::Occupied]
        );
    }

    #[test]
    fn origin_yaw_is_kept() {
        let dir = tmpdir("yaw");
        let y = GOOD.replace("[1.0, -2.0, 0.0]", "[1.0, -2.0, 0.5]");
        let g = load_map(write(&dir, &y, b"P5\n1 1\n255\n\x00")).unwrap();
        assert_eq!(g.origin, Pose2::new(1.0, -2.0, 0.5));
    }

    #[test]
    fn missing_yaml_is_io_error_naming_file() {
        let e = load_map("/nonexistent/mfnav/map.yaml").unwrap_err();
        assert!(matches!(e, MapError::Io { .. }));
        assert!(e.to_string().contains("/nonexistent/mfnav/map.yaml"));
    }
}
