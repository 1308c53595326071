//! The web page's files, embedded at compile time from `web/dist/` by
//! `player/build.rs` (every file there, under its path relative to `web/dist/`),
//! with their content types.

/// One embedded file of the page.
#[derive(Debug, Clone, Copy)]
pub struct Asset {
    /// Its path relative to `web/dist/`, `/`-separated (`index.html`, `app.js`).
    pub path: &'static str,
    /// Its bytes, as `web/dist/` held them when the player was built.
    pub bytes: &'static [u8],
}

impl Asset {
    /// Its `Content-Type`, from the extension ([`content_type`]).
    pub fn content_type(&self) -> &'static str {
        content_type(self.path)
    }
}

/// Every file of `web/dist/`, sorted by path; `index.html` is among them.
pub static ASSETS: &[Asset] = include!(concat!(env!("OUT_DIR"), "/web_assets.rs"));

/// The entry page, served at `/`.
pub const INDEX: &str = "index.html";

/// The `Content-Type` for a file name, by its extension (case-insensitive);
/// `application/octet-stream` for an unknown one (the `.osplat` files included).
pub fn content_type(name: &str) -> &'static str {
    let ext = name
        .rsplit_once('.')
        .map(|(_, e)| e.to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "html" | "htm" => "text/html; charset=utf-8",
        "js" | "mjs" => "text/javascript; charset=utf-8",
        "css" => "text/css; charset=utf-8",
        "json" | "map" => "application/json",
        "wasm" => "application/wasm",
        "svg" => "image/svg+xml",
        "png" => "image/png",
        "jpg" | "jpeg" => "image/jpeg",
        "webp" => "image/webp",
        "ico" => "image/x-icon",
        "txt" | "wgsl" | "glsl" | "vert" | "frag" => "text/plain; charset=utf-8",
        "woff2" => "font/woff2",
        _ => "application/octet-stream",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_index_is_embedded_and_paths_are_sorted_and_unique() {
        assert!(ASSETS.iter().any(|a| a.path == INDEX));
        assert!(ASSETS.windows(2).all(|w| w[0].path < w[1].path));
        assert!(
            ASSETS
                .iter()
                .all(|a| !a.path.starts_with('/') && !a.path.split('/').any(|s| s == ".."))
        );
    }

    #[test]
    fn content_types() {
        assert_eq!(content_type("index.html"), "text/html; charset=utf-8");
        assert_eq!(content_type("a/b/APP.JS"), "text/javascript; charset=utf-8");
        assert_eq!(content_type("x.wasm"), "application/wasm");
        assert_eq!(content_type("scan.osplat"), "application/octet-stream");
        assert_eq!(content_type("LICENSE"), "application/octet-stream");
    }
}
