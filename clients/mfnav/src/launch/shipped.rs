//! The shipped `deploy/` folder, inside the binary: descriptors, stack
//! configuration and worlds travel with an installed `mfnav`, so that `mfnav
//! up` works from any directory with the source tree gone. They are written
//! out once per version to the user's cache folder
//! (`$XDG_CACHE_HOME/mfnav/<version>/deploy`, else `~/.cache/...`, else the
//! temporary folder), because the processes read them from files.

use anyhow::Context;
use std::path::PathBuf;

macro_rules! ship {
    ($path:literal) => {
        (
            $path,
            include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../deploy/", $path)).as_slice(),
        )
    };
}

/// Every file of `deploy/` (path relative to it, content). A test checks
/// that the list is the folder.
pub const FILES: &[(&str, &[u8])] = &[
    ship!("bridge/operator.toml"),
    ship!("bridge/robot.toml"),
    ship!("config/stack.toml"),
    ship!("external-driver.toml"),
    ship!("external-lidar.toml"),
    ship!("fmt-course-realtime-bridged.toml"),
    ship!("fmt-course-realtime.toml"),
    ship!("fmt-course.toml"),
    ship!("noise-profiles.toml"),
    ship!("urg-sim.toml"),
    ship!("urg.toml"),
    ship!("worlds/README.md"),
    ship!("worlds/fmt-course/map.pgm"),
    ship!("worlds/fmt-course/map.yaml"),
    ship!("worlds/fmt-course/waypoints.yaml"),
    ship!("worlds/test-loop/map.pgm"),
    ship!("worlds/test-loop/map.yaml"),
    ship!("worlds/test-loop/waypoints.yaml"),
];

/// The folder the shipped files are written to.
fn cache_dir() -> PathBuf {
    let base = std::env::var_os("XDG_CACHE_HOME")
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
        .unwrap_or_else(std::env::temp_dir);
    base.join("mfnav")
        .join(env!("CARGO_PKG_VERSION"))
        .join("deploy")
}

/// The shipped `deploy/` folder on disk, written (again) where a file is
/// missing or differs.
pub fn materialise() -> anyhow::Result<PathBuf> {
    let dir = cache_dir();
    for (rel, bytes) in FILES {
        let path = dir.join(rel);
        if std::fs::read(&path).is_ok_and(|have| have == *bytes) {
            continue;
        }
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("creating {}", parent.display()))?;
        }
        // Written aside and renamed, so that two stacks starting at once
        // never read a half-written file.
        let tmp = path.with_extension(format!("tmp{}", std::process::id()));
        std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
        std::fs::rename(&tmp, &path).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(dir)
}

/// The shipped descriptor called `name` (`fmt-course`, `urg-sim.toml`), if
/// there is one.
pub fn descriptor(name: &str) -> Option<&'static str> {
    let file = if name.ends_with(".toml") {
        name.to_string()
    } else {
        format!("{name}.toml")
    };
    descriptors().find(|rel| *rel == file)
}

/// The shipped descriptors: the top-level files with processes.
pub fn descriptors() -> impl Iterator<Item = &'static str> {
    FILES
        .iter()
        .filter(|(rel, bytes)| {
            rel.ends_with(".toml")
                && !rel.contains('/')
                && String::from_utf8_lossy(bytes).contains("[[process]]")
        })
        .map(|(rel, _)| *rel)
}

/// Where `deploy/` is in the source tree (for the test of the list).
#[cfg(test)]
fn source_deploy() -> &'static std::path::Path {
    std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../deploy"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn files_under(dir: &std::path::Path, rel: &str, out: &mut Vec<String>) {
        for e in std::fs::read_dir(dir.join(rel)).unwrap() {
            let e = e.unwrap();
            let name = e.file_name().to_string_lossy().into_owned();
            let r = if rel.is_empty() {
                name
            } else {
                format!("{rel}/{name}")
            };
            if e.file_type().unwrap().is_dir() {
                files_under(dir, &r, out);
            } else {
                out.push(r);
            }
        }
    }

    #[test]
    fn the_list_is_the_deploy_folder() {
        let mut on_disk = Vec::new();
        files_under(source_deploy(), "", &mut on_disk);
        on_disk.sort();
        let mut listed: Vec<String> = FILES.iter().map(|(r, _)| r.to_string()).collect();
        listed.sort();
        assert_eq!(
            listed, on_disk,
            "add or remove the file in FILES (src/launch/shipped.rs)"
        );
    }

    #[test]
    fn descriptors_are_found_by_name() {
        assert_eq!(descriptor("fmt-course"), Some("fmt-course.toml"));
        assert_eq!(descriptor("urg-sim.toml"), Some("urg-sim.toml"));
        assert_eq!(descriptor("stack"), None);
        assert_eq!(descriptor("worlds/README"), None);
        assert_eq!(
            descriptor("noise-profiles"),
            None,
            "a configuration, not a descriptor"
        );
    }
}
