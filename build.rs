//! Captures what the provenance record says of the build (`src/provenance.rs`): the git
//! revision and whether the tree was dirty, the compiler and the target. Outside a git
//! checkout, or without git, each is "unknown": never a build failure. On Linux it also has
//! the binary's debug sections compressed (see below).

use std::process::Command;

fn output(cmd: &str, args: &[&str]) -> Option<String> {
    let out = Command::new(cmd).args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    let revision = output("git", &["rev-parse", "HEAD"]).unwrap_or_else(|| "unknown".into());
    // Tracked files changed (untracked ones do not make a build differ).
    let dirty = match output("git", &["status", "--porcelain", "--untracked-files=no"]) {
        Some(s) if revision != "unknown" => {
            if s.is_empty() {
                "false"
            } else {
                "true"
            }
        }
        _ => "unknown",
    };
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let rustc = output(&rustc, &["-V"]).unwrap_or_else(|| "unknown".into());
    let target = std::env::var("TARGET").unwrap_or_else(|_| "unknown".into());
    println!("cargo:rustc-env=SHEPHERD_GIT_REVISION={revision}");
    println!("cargo:rustc-env=SHEPHERD_GIT_DIRTY={dirty}");
    println!("cargo:rustc-env=SHEPHERD_RUSTC={rustc}");
    println!("cargo:rustc-env=SHEPHERD_TARGET={target}");
    // The release profile keeps line tables (file:line in backtraces and in `perf`), which
    // are most of the binary: 240 of its 260 MB. Compressed by the linker (zlib, which the
    // standard library's backtrace reads; it does not read zstd) the binary is 64 MB and
    // backtraces still name file and line. Only the `shepherd` binary's own link: no other
    // crate is rebuilt for it.
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo:rustc-link-arg-bins=-Wl,--compress-debug-sections=zlib");
    }
    // A commit, a checkout or an edit of the sources runs this again (only paths that exist:
    // cargo runs a script with a missing one on every build).
    for path in [
        ".git/HEAD",
        ".git/index",
        ".git/refs",
        ".git/packed-refs",
        "src",
        "Cargo.toml",
    ] {
        if std::path::Path::new(path).exists() {
            println!("cargo:rerun-if-changed={path}");
        }
    }
}
