//! Confining an asset's file references to its own folder.
//!
//! Models come from strangers. A glTF buffer or image URI, an OBJ `mtllib` or an MTL `map_*` could
//! name `/etc/passwd`, `../../secret`, a symlink out of the folder, or `https://…`. Every reference
//! goes through [`AssetResolver`], which resolves it relative to the asset's folder and refuses what
//! leads outside it — unless the user opted in with `--allow-external-files` — and refuses every
//! non-file URI always: the renderer never touches the network.

use std::path::{Component, Path, PathBuf};

/// Resolves file references of one asset.
#[derive(Clone, Debug)]
pub struct AssetResolver {
    /// The asset's folder, canonical when it exists.
    root: PathBuf,
    /// Allow absolute paths, `..` escapes and symlinks leading outside `root`.
    allow_external: bool,
}

impl AssetResolver {
    /// A resolver for references made by the file `asset`.
    pub fn for_asset(asset: &Path, allow_external: bool) -> Self {
        let dir = asset.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let root = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
        AssetResolver { root, allow_external }
    }

    /// The folder references are confined to.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Resolves a URI reference (glTF `uri`): percent-decoded first, then checked as a path.
    /// `data:` URIs are not files; the caller decodes them and must not call this.
    pub fn resolve_uri(&self, uri: &str) -> Result<PathBuf, String> {
        if let Some(scheme) = uri_scheme(uri) {
            if scheme.eq_ignore_ascii_case("data") {
                return Err(format!("'{uri}': a data URI is not a file reference"));
            }
            if !scheme.eq_ignore_ascii_case("file") {
                return Err(format!(
                    "'{}': {scheme}: URIs are refused (the renderer never reads from the network)",
                    shorten(uri)
                ));
            }
            // file:///abs/path or file:rel — what follows is a path, possibly percent-encoded.
            let rest = &uri[scheme.len() + 1..];
            let rest = rest.strip_prefix("//").map(|r| r.strip_prefix("localhost").unwrap_or(r)).unwrap_or(rest);
            return self.resolve_path(&decode(rest, uri)?);
        }
        self.resolve_path(&decode(uri, uri)?)
    }

    /// Resolves a plain path reference (OBJ `mtllib`, MTL `map_Kd`), relative to the asset's folder.
    pub fn resolve_path(&self, reference: &str) -> Result<PathBuf, String> {
        if reference.is_empty() {
            return Err("empty file reference".into());
        }
        if reference.contains('\0') {
            return Err(format!("'{}': file reference contains a NUL byte", shorten(reference)));
        }
        // Windows-style separators and drive letters are treated the same on every platform, so a
        // reference means the same thing wherever the asset is rendered.
        let normalized = reference.replace('\\', "/");
        let is_absolute = normalized.starts_with('/') || has_drive_letter(&normalized);
        if self.allow_external {
            let p = Path::new(&normalized);
            return Ok(if is_absolute { p.to_path_buf() } else { self.root.join(p) });
        }
        if is_absolute {
            return Err(format!(
                "'{}': absolute path refused (it is outside the asset's folder; pass --allow-external-files to allow it)",
                shorten(reference)
            ));
        }
        // Lexical check: `..` may not climb above the asset's folder.
        let mut depth = 0usize;
        let mut rel = PathBuf::new();
        for c in Path::new(&normalized).components() {
            match c {
                Component::Normal(part) => {
                    depth += 1;
                    rel.push(part);
                }
                Component::CurDir => {}
                Component::ParentDir => {
                    if depth == 0 {
                        return Err(format!(
                            "'{}': leads outside the asset's folder (pass --allow-external-files to allow it)",
                            shorten(reference)
                        ));
                    }
                    depth -= 1;
                    rel.pop();
                }
                Component::RootDir | Component::Prefix(_) => {
                    return Err(format!("'{}': absolute path refused", shorten(reference)));
                }
            }
        }
        let joined = self.root.join(&rel);
        // Symlinks: the real location must still be inside the folder.
        if let Ok(real) = joined.canonicalize() {
            if !real.starts_with(&self.root) {
                return Err(format!(
                    "'{}': a symbolic link leads outside the asset's folder (pass --allow-external-files to allow it)",
                    shorten(reference)
                ));
            }
            return Ok(real);
        }
        Ok(joined)
    }
}

/// Reads a referenced file, at most `max_len` bytes of it. Only regular files are read: a
/// reference to a FIFO or a device (`/dev/zero`, `/dev/stdin`, reachable with
/// `--allow-external-files`) would otherwise block or never end.
pub fn read_referenced_file(file: &Path, max_len: Option<u64>) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let meta = std::fs::metadata(file).map_err(|e| format!("cannot read {}: {e}", file.display()))?;
    if !meta.is_file() {
        return Err(format!("{} is not a regular file", file.display()));
    }
    let f = std::fs::File::open(file).map_err(|e| format!("cannot read {}: {e}", file.display()))?;
    let len = max_len.map_or(meta.len(), |m| m.min(meta.len()));
    let mut out = Vec::with_capacity(len as usize);
    f.take(len).read_to_end(&mut out).map_err(|e| format!("cannot read {}: {e}", file.display()))?;
    Ok(out)
}

/// The scheme of `s` if it starts like a URI (`scheme:` with a letter then letters, digits, `+-.`),
/// not counting single-letter Windows drives (`C:`).
fn uri_scheme(s: &str) -> Option<&str> {
    let colon = s.find(':')?;
    let scheme = &s[..colon];
    let mut chars = scheme.chars();
    let first = chars.next()?;
    (first.is_ascii_alphabetic()
        && scheme.len() > 1
        && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.')))
    .then_some(scheme)
}

fn has_drive_letter(s: &str) -> bool {
    let b = s.as_bytes();
    b.len() >= 2 && b[0].is_ascii_alphabetic() && b[1] == b':'
}

fn decode(s: &str, original: &str) -> Result<String, String> {
    urlencoding::decode(s)
        .map(|c| c.into_owned())
        .map_err(|_| format!("'{}': percent-encoding does not decode to UTF-8", shorten(original)))
}

/// Long references (a hostile file can hold megabytes) are cut for messages.
fn shorten(s: &str) -> String {
    const MAX: usize = 120;
    if s.chars().count() <= MAX {
        s.to_string()
    } else {
        format!("{}…", s.chars().take(MAX).collect::<String>())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tree() -> (PathBuf, AssetResolver) {
        // One folder per call: tests run in parallel, and rewriting a shared file while another
        // test reads it made `read_referenced_file` see it empty now and then.
        static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let base = std::env::temp_dir().join(format!("prtracer-resolve-{}-{call}", std::process::id()));
        let asset_dir = base.join("asset");
        std::fs::create_dir_all(asset_dir.join("textures")).unwrap();
        std::fs::write(asset_dir.join("textures/a.png"), b"x").unwrap();
        std::fs::write(base.join("secret.txt"), b"s").unwrap();
        #[cfg(unix)]
        {
            let _ = std::os::unix::fs::symlink(base.join("secret.txt"), asset_dir.join("link.png"));
            let _ = std::os::unix::fs::symlink(asset_dir.join("textures/a.png"), asset_dir.join("inner.png"));
        }
        let r = AssetResolver::for_asset(&asset_dir.join("model.gltf"), false);
        (base, r)
    }

    #[test]
    fn inside_references_resolve() {
        let (_, r) = tree();
        assert!(r.resolve_path("textures/a.png").unwrap().ends_with("textures/a.png"));
        assert!(r.resolve_path("./textures/../textures/a.png").unwrap().ends_with("textures/a.png"));
        assert!(r.resolve_uri("textures%2Fa.png").unwrap().ends_with("textures/a.png"));
        assert!(r.resolve_path("textures\\a.png").unwrap().ends_with("textures/a.png"));
        // A file that does not exist resolves (the loader reports it missing).
        assert!(r.resolve_path("missing.bin").unwrap().ends_with("missing.bin"));
        #[cfg(unix)]
        assert!(r.resolve_path("inner.png").unwrap().ends_with("textures/a.png"), "links inside are fine");
    }

    #[test]
    fn escapes_are_refused() {
        let (_, r) = tree();
        for bad in
            ["../secret.txt", "textures/../../secret.txt", "/etc/passwd", "C:\\Windows\\win.ini", "..\\secret.txt"]
        {
            assert!(r.resolve_path(bad).is_err(), "{bad} should be refused");
        }
        for bad in
            ["%2e%2e/secret.txt", "..%2Fsecret.txt", "%2Fetc%2Fpasswd", "file:///etc/passwd", "file:../secret.txt"]
        {
            let e = r.resolve_uri(bad).unwrap_err();
            assert!(e.contains("outside") || e.contains("absolute"), "{bad}: {e}");
        }
        #[cfg(unix)]
        assert!(r.resolve_path("link.png").unwrap_err().contains("symbolic link"));
    }

    #[test]
    fn network_uris_are_always_refused() {
        let (_, _) = tree();
        let open = AssetResolver::for_asset(Path::new("x/model.gltf"), true);
        for uri in ["http://example.com/a.bin", "https://x/y.png", "ftp://h/f", "HTTP://X/Y", "smb://share/f"] {
            let e = open.resolve_uri(uri).unwrap_err();
            assert!(e.contains("network"), "{uri}: {e}");
        }
    }

    #[test]
    fn the_flag_allows_external_files() {
        let (base, _) = tree();
        let r = AssetResolver::for_asset(&base.join("asset/model.gltf"), true);
        assert!(r.resolve_path("../secret.txt").is_ok());
        assert_eq!(r.resolve_path("/etc/hosts").unwrap(), PathBuf::from("/etc/hosts"));
        #[cfg(unix)]
        assert!(r.resolve_path("link.png").is_ok());
    }

    #[test]
    fn only_regular_files_are_read_and_only_what_is_asked() {
        let (base, _) = tree();
        assert_eq!(read_referenced_file(&base.join("secret.txt"), None).unwrap(), b"s");
        assert_eq!(read_referenced_file(&base.join("secret.txt"), Some(0)).unwrap(), b"");
        assert!(read_referenced_file(&base, None).unwrap_err().contains("not a regular file"));
        #[cfg(unix)]
        assert!(read_referenced_file(Path::new("/dev/zero"), None).unwrap_err().contains("not a regular file"));
    }

    #[test]
    fn messages_are_bounded() {
        let (_, r) = tree();
        let long = format!("/{}", "a".repeat(10_000));
        assert!(r.resolve_path(&long).unwrap_err().len() < 300);
        assert!(r.resolve_path("a\0b").is_err());
    }
}
