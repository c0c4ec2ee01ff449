//! A new user's walk: `cargo install --path clients/mfnav` into a folder of
//! its own, then `mfnav up` from another folder, with nothing of the source
//! tree on the way: no stack binaries beside the installed `mfnav` (it runs
//! the processes itself), no `deploy/` in the working directory (the
//! shipped descriptor, configuration and world travel inside the binary),
//! a cache folder of the test's own. The paper's course must finish.
//!
//! `--debug` and the workspace's target folder: the install reuses the
//! test build's artifacts instead of a release build from scratch.

use std::path::{Path, PathBuf};
use std::process::Command;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn cargo_install_then_mfnav_up_finishes_away_from_the_source_tree() {
    let root = std::env::temp_dir().join(format!("mfnav-install-walk-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let (prefix, home, cwd) = (root.join("prefix"), root.join("home"), root.join("work"));
    for d in [&home, &cwd] {
        std::fs::create_dir_all(d).unwrap();
    }
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace().join("target"));
    let out = Command::new(&cargo)
        .current_dir(workspace())
        .args([
            "install",
            "--locked",
            "--debug",
            "--path",
            "clients/mfnav",
            "--root",
        ])
        .arg(&prefix)
        .env("CARGO_TARGET_DIR", &target)
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "cargo install failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bin = prefix.join("bin");
    let installed: Vec<String> = std::fs::read_dir(&bin)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(installed, ["mfnav"], "one binary is the whole stack");

    let ns = mfnav_testkit::unique_namespace("install-walk");
    let run = Command::new(bin.join("mfnav"))
        .current_dir(&cwd)
        .args(["up", "--mode", "lockstep", "--quiet", "--namespace", &ns])
        // Nothing of the build on the search path; a cache of the test's own.
        .env("PATH", "/usr/bin:/bin")
        .env("HOME", &home)
        .env("XDG_CACHE_HOME", home.join(".cache"))
        .output()
        .expect("the installed mfnav runs");
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        run.status.success(),
        "mfnav up: {:?}\n{stdout}\n{stderr}",
        run.status
    );
    assert!(
        stdout.contains("finished") && stdout.contains("10 of 10 waypoints"),
        "{stdout}"
    );
    assert!(
        home.join(".cache/mfnav")
            .join(env!("CARGO_PKG_VERSION"))
            .join("deploy/worlds/fmt-course/map.pgm")
            .is_file(),
        "the shipped world was written to the cache"
    );
    let _ = std::fs::remove_dir_all(&root);
}
