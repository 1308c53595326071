//! Embeds the built web page: lists every file under `../web/dist/` into
//! `$OUT_DIR/web_assets.rs` as `include_bytes!` entries (`src/serve/assets.rs`
//! includes it), so `octaplay serve` and `export-web` need no npm. Cargo reruns this
//! when anything under `web/dist/` changes.

use std::path::{Path, PathBuf};

fn walk(dir: &Path, rel: &str, out: &mut Vec<(String, PathBuf)>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("reading {}: {e}", dir.display()))
        .map(|e| e.unwrap_or_else(|e| panic!("reading {}: {e}", dir.display())))
        .collect();
    entries.sort_by_key(|e| e.file_name());
    for e in entries {
        let name = e.file_name().into_string().unwrap_or_else(|n| {
            panic!("web/dist/{rel}{n:?}: file names in web/dist/ must be UTF-8")
        });
        let path = e.path();
        let rel_name = format!("{rel}{name}");
        let meta =
            std::fs::metadata(&path).unwrap_or_else(|err| panic!("web/dist/{rel_name}: {err}"));
        if meta.is_dir() {
            walk(&path, &format!("{rel_name}/"), out);
        } else if meta.is_file() {
            assert!(
                !rel_name.contains(['\\', '"', '?', '#', '%']) && !rel_name.starts_with("files/"),
                "web/dist/{rel_name}: a served asset's name has none of \\ \" ? # % and is not \
                 under files/ (the named .osplat files' URL prefix)"
            );
            out.push((rel_name, path));
        }
    }
}

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    let dist = manifest.join("../web/dist");
    println!("cargo:rerun-if-changed={}", dist.display());
    assert!(
        dist.is_dir(),
        "{}: missing; the player embeds the web page built into web/dist/ (committed)",
        dist.display()
    );
    let mut files = Vec::new();
    walk(&dist, "", &mut files);
    assert!(
        files.iter().any(|(n, _)| n == "index.html"),
        "web/dist/index.html: missing; the page's entry point is embedded as /"
    );
    let mut code = String::from("&[\n");
    for (name, path) in &files {
        let abs = path.canonicalize().unwrap();
        code.push_str(&format!(
            "    Asset {{ path: {name:?}, bytes: include_bytes!({:?}) }},\n",
            abs.to_str().expect("a UTF-8 path for web/dist/")
        ));
    }
    code.push_str("]\n");
    let out = PathBuf::from(std::env::var("OUT_DIR").unwrap()).join("web_assets.rs");
    std::fs::write(&out, code).unwrap();
}
