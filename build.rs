//! Embeds the dashboard: writes `$OUT_DIR/dashboard_assets.rs`, a table of every file under `static/`
//! (but the README's screenshots in `static/img/`) with its bytes (`include_bytes!`) and an ETag (a
//! 64-bit FNV-1a hash of the content), so `clausal serve` needs no files beside the binary.

use std::fs;
use std::path::{Path, PathBuf};

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
        .map(|e| e.expect("a directory entry").path())
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            files(&path, out);
        } else {
            out.push(path);
        }
    }
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

fn main() {
    let root =
        PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets it")).join("static");
    println!("cargo:rerun-if-changed=static");
    let mut all = Vec::new();
    files(&root, &mut all);
    let mut table = String::from(
        "/// Every embedded dashboard file: path under `static/`, bytes, ETag.\npub static ASSETS: &[(&str, &[u8], &str)] = &[\n",
    );
    for path in all {
        let relative = path
            .strip_prefix(&root)
            .expect("under static/")
            .to_string_lossy()
            .replace('\\', "/");
        if relative.starts_with("img/") {
            continue;
        }
        println!("cargo:rerun-if-changed={}", path.display());
        let bytes =
            fs::read(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        table.push_str(&format!(
            "    ({relative:?}, include_bytes!({:?}), \"\\\"{:016x}\\\"\"),\n",
            path.display().to_string(),
            fnv1a(&bytes)
        ));
    }
    table.push_str("];\n");
    let out =
        PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets it")).join("dashboard_assets.rs");
    fs::write(out, table).expect("OUT_DIR is writable");
}
