//! Validators: the strong `ETag` of a served file or asset, `If-Range` and
//! `If-None-Match` (RFC 9110 §8.8, §13.1.2, §13.1.5), as pure functions.
//!
//! A file's ETag is built from the metadata of the open file: device, inode, size
//! and modification time in nanoseconds. Rewriting the file in place (size or
//! mtime change) or replacing it by a rename (the project's atomic writers: new
//! inode) changes it, so a client resuming with `If-Range` gets the new file whole
//! (`200`) instead of a mix of two versions. It is strong in the sense of RFC 9110
//! as far as the file system's mtime is: two writes within one mtime tick that keep
//! the size would not be told apart (ext4, xfs, btrfs keep nanoseconds). An embedded
//! asset's ETag is a hash of its bytes.

use std::time::{Duration, SystemTime};

/// The strong ETag (quoted) of a file from its metadata.
pub fn file_etag(dev: u64, ino: u64, len: u64, mtime_ns: i128) -> String {
    format!("\"{dev:x}-{ino:x}-{len:x}-{:x}\"", mtime_ns as u128)
}

/// The strong ETag (quoted) of in-memory bytes: their xxh3-64.
pub fn bytes_etag(bytes: &[u8]) -> String {
    format!("\"x{:016x}\"", xxhash_rust::xxh3::xxh3_64(bytes))
}

/// Whether an `If-Range` value lets the `Range` header apply to the current
/// representation (else the answer is the whole representation, `200`).
///
/// An entity tag must be strong and equal to `etag` (strong comparison; a weak
/// `W/"..."` never matches). An HTTP date must equal `last_modified` to the second,
/// and is taken as a validator only when `last_modified` is at least one second
/// before `now` (RFC 9110 §13.1.5: otherwise the date is weak). Anything else,
/// unparsable values included, does not match.
pub fn if_range_matches(
    value: &str,
    etag: &str,
    last_modified: Option<SystemTime>,
    now: SystemTime,
) -> bool {
    let v = value.trim_matches([' ', '\t']);
    if v.starts_with('"') {
        return v == etag && is_strong_etag(v);
    }
    if v.starts_with("W/") {
        return false;
    }
    let (Ok(date), Some(lm)) = (httpdate::parse_http_date(v), last_modified) else {
        return false;
    };
    let lm_s = truncate_to_seconds(lm);
    lm_s == date && lm_s + Duration::from_secs(1) <= now
}

/// Whether an `If-None-Match` value matches `etag` (weak comparison: `W/` is
/// ignored on either side; `*` matches any current representation). A match turns a
/// `GET`/`HEAD` into `304 Not Modified`.
pub fn if_none_match_matches(value: &str, etag: &str) -> bool {
    let strip = |t: &str| {
        t.trim_matches([' ', '\t'])
            .trim_start_matches("W/")
            .to_owned()
    };
    let ours = strip(etag);
    value.split(',').any(|t| {
        let t = t.trim_matches([' ', '\t']);
        t == "*" || (t.starts_with("W/\"") || t.starts_with('"')) && strip(t) == ours
    })
}

/// A quoted entity tag without `W/` and without a quote inside.
fn is_strong_etag(t: &str) -> bool {
    t.len() >= 2 && t.ends_with('"') && !t[1..t.len() - 1].contains('"')
}

/// `t` rounded down to whole seconds since the epoch (HTTP dates have seconds).
pub fn truncate_to_seconds(t: SystemTime) -> SystemTime {
    match t.duration_since(SystemTime::UNIX_EPOCH) {
        Ok(d) => SystemTime::UNIX_EPOCH + Duration::from_secs(d.as_secs()),
        Err(_) => SystemTime::UNIX_EPOCH,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn etags_change_with_every_part_of_the_identity() {
        let base = file_etag(1, 2, 3, 4);
        assert!(is_strong_etag(&base), "{base}");
        for other in [
            file_etag(9, 2, 3, 4),
            file_etag(1, 9, 3, 4),
            file_etag(1, 2, 9, 4),
            file_etag(1, 2, 3, 5),
        ] {
            assert_ne!(base, other);
        }
        assert_eq!(bytes_etag(b"abc"), bytes_etag(b"abc"));
        assert_ne!(bytes_etag(b"abc"), bytes_etag(b"abd"));
        // A pre-epoch mtime still gives one well-formed tag.
        assert!(is_strong_etag(&file_etag(1, 2, 3, -5)));
    }

    #[test]
    fn if_range_with_entity_tags() {
        let now = SystemTime::now();
        let e = file_etag(1, 2, 3, 4);
        assert!(if_range_matches(&e, &e, None, now));
        assert!(if_range_matches(&format!(" {e} "), &e, None, now));
        assert!(!if_range_matches(&file_etag(1, 2, 3, 5), &e, None, now));
        assert!(!if_range_matches(&format!("W/{e}"), &e, None, now));
        assert!(!if_range_matches("\"\"", &e, None, now));
        assert!(!if_range_matches("garbage", &e, None, now));
        assert!(!if_range_matches("", &e, None, now));
    }

    #[test]
    fn if_range_with_dates() {
        let lm = SystemTime::UNIX_EPOCH + Duration::from_millis(1_700_000_000_250);
        let later = lm + Duration::from_secs(60);
        let date = httpdate::fmt_http_date(lm);
        assert!(if_range_matches(&date, "\"e\"", Some(lm), later));
        // Another second: no match; no Last-Modified: no match.
        let other = httpdate::fmt_http_date(lm + Duration::from_secs(1));
        assert!(!if_range_matches(&other, "\"e\"", Some(lm), later));
        assert!(!if_range_matches(&date, "\"e\"", None, later));
        // A date within the second of the modification is weak: no match.
        assert!(!if_range_matches(&date, "\"e\"", Some(lm), lm));
    }

    #[test]
    fn if_none_match() {
        let e = "\"abc\"";
        assert!(if_none_match_matches("\"abc\"", e));
        assert!(if_none_match_matches("W/\"abc\"", e));
        assert!(if_none_match_matches("\"x\", \"abc\"", e));
        assert!(if_none_match_matches("*", e));
        assert!(!if_none_match_matches("\"abd\"", e));
        assert!(!if_none_match_matches("abc", e));
        assert!(!if_none_match_matches("", e));
    }
}
