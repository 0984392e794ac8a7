//! `fmuResourceLocation` → a path, for Windows and Unix alike.
//!
//! FMI 2.0 passes the unpacked `resources/` folder as a URI (RFC 3986, RFC 8089 for `file:`).
//! What importers actually send varies: `file:///C:/x/resources` (the standard form on
//! Windows), `file:/C:/x`, `file://localhost/...`, `file:///C|/x` (the legacy drive form),
//! `file://C:/x` (a drive letter where the host belongs), `file://server/share/x` (UNC),
//! percent-encoded or raw spaces, and, from tools of FMI 1.0 habits, a plain absolute path.
//! [`resource_path`] decodes all of them for either platform's path syntax, so both are
//! unit-tested on any host; [`file_uri_to_path`] is the native one.

use std::path::PathBuf;

/// Which platform's path syntax a URI is decoded to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathStyle {
    /// `/a/b`; a drive letter is an ordinary path component (`/C:/x`).
    Unix,
    /// `C:\a\b`, `\\server\share\b`; `/` becomes `\`.
    Windows,
}

impl PathStyle {
    /// The style of the platform this library was built for.
    pub const NATIVE: PathStyle = if cfg!(windows) { PathStyle::Windows } else { PathStyle::Unix };
}

/// Decodes `%XX` escapes (UTF-8 as a whole); raw characters, spaces included, pass through.
fn percent_decode(s: &str) -> Result<String, String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = b.get(i + 1..i + 3).and_then(|h| std::str::from_utf8(h).ok()).and_then(|h| u8::from_str_radix(h, 16).ok());
            match hex {
                Some(0) => return Err("%00 (a NUL byte) in the path".into()),
                Some(x) => out.push(x),
                None => return Err(format!("bad percent-encoding at byte {i} ('%' must be followed by two hex digits)")),
            }
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).map_err(|_| "percent-encoded bytes are not UTF-8".into())
}

/// `C:`, `c|`: a drive letter as it appears in a URI's path or authority.
fn is_drive(s: &str) -> bool {
    let b = s.as_bytes();
    b.len() == 2 && b[0].is_ascii_alphabetic() && (b[1] == b':' || b[1] == b'|')
}

/// The scheme of `s` (RFC 3986: a letter, then letters, digits, `+`, `-`, `.`), if any.
fn scheme(s: &str) -> Option<(&str, &str)> {
    let colon = s.find(':')?;
    let (sch, rest) = (&s[..colon], &s[colon + 1..]);
    let mut c = sch.chars();
    let ok = c.next().is_some_and(|c| c.is_ascii_alphabetic()) && c.all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c));
    ok.then_some((sch, rest))
}

/// A decoded local path (`/`-separated, possibly with a drive letter after a leading `/`) in
/// the syntax of `style`.
fn finish(path: &str, style: PathStyle) -> Result<String, String> {
    match style {
        PathStyle::Unix => {
            if !path.starts_with('/') {
                return Err(format!("'{path}' is not an absolute path"));
            }
            Ok(path.to_string())
        }
        PathStyle::Windows => {
            let p = path.replace('/', "\\");
            // "\C:\x" (from file:///C:/x) and "C|\x" (legacy) are the drive path "C:\x"
            let body = p.strip_prefix('\\').filter(|r| is_drive(r.get(..2).unwrap_or(""))).unwrap_or(&p);
            if is_drive(body.get(..2).unwrap_or("")) {
                let rest = &body[2..];
                if !(rest.is_empty() || rest.starts_with('\\')) {
                    return Err(format!("'{path}': a drive letter must be followed by a path separator"));
                }
                let rest = if rest.is_empty() { "\\" } else { rest };
                return Ok(format!("{}:{rest}", &body[..1]));
            }
            if !p.starts_with('\\') {
                return Err(format!("'{path}' is not an absolute path"));
            }
            // "\x" (the current drive's root) or "\\server\share\x" (UNC)
            Ok(p)
        }
    }
}

/// The local path that `fmuResourceLocation` names, in the syntax of `style`; `Err` says why
/// the location is unusable (another scheme, a remote host on Unix, bad percent-encoding, a
/// relative path).
pub fn resource_path(uri: &str, style: PathStyle) -> Result<String, String> {
    let plain = |p: &str| finish(p, style).map_err(|e| format!("not a file: URI, and {e}"));
    let Some((sch, rest)) = scheme(uri) else {
        // no scheme: a plain path (FMI 1.0 habit) on either platform
        return plain(uri);
    };
    if sch.len() == 1 && style == PathStyle::Windows {
        // `C:\x` or `C:/x`: a plain Windows path whose drive letter looks like a scheme
        return plain(uri);
    }
    if !sch.eq_ignore_ascii_case("file") {
        return Err(format!("unsupported URI scheme '{sch}:' (this FMU reads its resources from a file: URI)"));
    }
    let path = match rest.strip_prefix("//") {
        Some(r) => {
            let end = r.find(['/', '\\']).unwrap_or(r.len());
            let (host, path) = (&r[..end], &r[end..]);
            let host = percent_decode(host)?;
            if host.is_empty() || host.eq_ignore_ascii_case("localhost") {
                percent_decode(path)?
            } else if style == PathStyle::Windows && is_drive(&host) {
                // file://C:/x: the drive letter where the host belongs
                format!("/{host}{}", percent_decode(path)?)
            } else if style == PathStyle::Windows {
                // file://server/share/x: UNC \\server\share\x
                format!("//{host}{}", percent_decode(path)?)
            } else {
                return Err(format!("file URI with the remote host '{host}' (only local paths: file:///path or file://localhost/path)"));
            }
        }
        None if style == PathStyle::Windows && is_drive(rest.get(..2).unwrap_or("")) => {
            // file:C:/x
            format!("/{}", percent_decode(rest)?)
        }
        None => percent_decode(rest)?,
    };
    finish(&path, style)
}

/// [`resource_path`] for the platform this library runs on.
pub fn file_uri_to_path(uri: &str) -> Result<PathBuf, String> {
    resource_path(uri, PathStyle::NATIVE).map(PathBuf::from)
}

#[cfg(test)]
mod tests {
    use super::PathStyle::{Unix, Windows};
    use super::*;

    fn both(uri: &str) -> (Result<String, String>, Result<String, String>) {
        (resource_path(uri, Windows), resource_path(uri, Unix))
    }

    fn ok(s: &str) -> Result<String, String> {
        Ok(s.to_string())
    }

    #[test]
    fn the_standard_windows_form_is_a_drive_path() {
        // the bug this module fixes: /C:/path on Windows, and a silent fallback
        assert_eq!(both("file:///C:/Users/me/fmu/resources"), (ok(r"C:\Users\me\fmu\resources"), ok("/C:/Users/me/fmu/resources")));
        assert_eq!(both("file:///c:/x/"), (ok(r"c:\x\"), ok("/c:/x/")));
        assert_eq!(resource_path("FILE:///D:/x", Windows), ok(r"D:\x"));
        assert_eq!(resource_path("file:///C:", Windows), ok(r"C:\"));
        // wine's drive for the Unix root, as the wine test passes it
        assert_eq!(resource_path("file:///Z:/tmp/a%20b/resources", Windows), ok(r"Z:\tmp\a b\resources"));
    }

    #[test]
    fn one_slash_and_no_slash_forms() {
        assert_eq!(both("file:/C:/path/resources"), (ok(r"C:\path\resources"), ok("/C:/path/resources")));
        assert_eq!(both("file:/tmp/x"), (ok(r"\tmp\x"), ok("/tmp/x")));
        assert_eq!(resource_path("file:C:/x", Windows), ok(r"C:\x"));
        assert!(resource_path("file:tmp/x", Unix).is_err(), "relative");
    }

    #[test]
    fn localhost_is_the_local_machine() {
        assert_eq!(both("file://localhost/C:/x/resources"), (ok(r"C:\x\resources"), ok("/C:/x/resources")));
        assert_eq!(both("file://localhost/tmp/x"), (ok(r"\tmp\x"), ok("/tmp/x")));
        assert_eq!(both("file://LocalHost/tmp/x").1, ok("/tmp/x"));
    }

    #[test]
    fn unix_paths() {
        assert_eq!(both("file:///tmp/fmu/resources"), (ok(r"\tmp\fmu\resources"), ok("/tmp/fmu/resources")));
        // ecos-style four slashes: an empty authority and the path //tmp/x (the same on Linux)
        assert_eq!(resource_path("file:////tmp/x", Unix), ok("//tmp/x"));
    }

    #[test]
    fn percent_encoding_and_spaces() {
        assert_eq!(
            both("file:///C:/My%20Documents/fmu/resources"),
            (ok(r"C:\My Documents\fmu\resources"), ok("/C:/My Documents/fmu/resources"))
        );
        // raw spaces, as some tools send them
        assert_eq!(both("file:///C:/My Documents/r"), (ok(r"C:\My Documents\r"), ok("/C:/My Documents/r")));
        assert_eq!(both("file:///tmp/a%20b/res").1, ok("/tmp/a b/res"));
        // an encoded drive colon, UTF-8, and %25 (a literal '%')
        assert_eq!(resource_path("file:///C%3A/x", Windows), ok(r"C:\x"));
        assert_eq!(both("file:///tmp/caf%C3%A9/100%25").1, ok("/tmp/café/100%"));
        assert_eq!(resource_path("file:///C:/caf%c3%a9", Windows), ok(r"C:\café"));
        // malformed escapes are errors, never a guess
        for bad in ["file:///tmp/a%2", "file:///tmp/a%zz", "file:///tmp/%FF%FE", "file:///tmp/a%00b"] {
            assert!(resource_path(bad, Unix).is_err(), "{bad}");
            assert!(resource_path(bad, Windows).is_err(), "{bad}");
        }
    }

    #[test]
    fn legacy_and_sloppy_windows_forms() {
        assert_eq!(resource_path("file:///C|/x/resources", Windows), ok(r"C:\x\resources"));
        assert_eq!(resource_path("file://C:/x/resources", Windows), ok(r"C:\x\resources"));
        assert_eq!(resource_path(r"file:///C:\x\resources", Windows), ok(r"C:\x\resources"));
        assert!(resource_path("file:///C:x", Windows).is_err(), "drive-relative");
    }

    #[test]
    fn unc_paths_on_windows_only() {
        assert_eq!(resource_path("file://server/share/fmu/resources", Windows), ok(r"\\server\share\fmu\resources"));
        assert_eq!(resource_path("file:////server/share/x", Windows), ok(r"\\server\share\x"));
        let e = resource_path("file://server/share/x", Unix).unwrap_err();
        assert!(e.contains("remote host 'server'"), "{e}");
    }

    #[test]
    fn plain_paths_are_accepted() {
        assert_eq!(resource_path(r"C:\x\resources", Windows), ok(r"C:\x\resources"));
        assert_eq!(resource_path("C:/x/resources", Windows), ok(r"C:\x\resources"));
        assert_eq!(resource_path("/tmp/x/resources", Unix), ok("/tmp/x/resources"));
        assert!(resource_path("resources", Unix).is_err());
        assert!(resource_path("resources", Windows).is_err());
    }

    #[test]
    fn other_schemes_are_refused() {
        for uri in ["http://example.com/resources", "https://x/y", "ftp://x/y"] {
            let (w, u) = both(uri);
            assert!(w.unwrap_err().contains("unsupported URI scheme"), "{uri}");
            assert!(u.unwrap_err().contains("unsupported URI scheme"), "{uri}");
        }
        // on Unix a one-letter scheme is a scheme, not a drive
        assert!(resource_path("C:/x", Unix).unwrap_err().contains("unsupported URI scheme 'C:'"));
    }

    #[test]
    fn native_decoding() {
        if cfg!(windows) {
            assert_eq!(file_uri_to_path("file:///C:/a%20b"), Ok(PathBuf::from(r"C:\a b")));
        } else {
            assert_eq!(file_uri_to_path("file:///tmp/a%20b/res"), Ok(PathBuf::from("/tmp/a b/res")));
        }
    }
}
