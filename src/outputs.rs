//! What a command writes, kept from what the user owns.
//!
//! - [`check_paths`]: every path a command writes (a recording, its partial file, a Rerun
//!   file, a folder of frames, meshes or a report) against every path it reads and against
//!   each other: the same file (by its canonical path, or, on Unix, its device and inode, so a
//!   hard link or a symbolic link is the file it names), a written file inside a folder read,
//!   or a file read inside a folder written, is refused before anything is opened.
//! - [`own_folder`]: a folder a command fills with files of its own naming (rendered frames,
//!   meshes, a report, a synthetic clip, a sweep) is one it created: new or empty, it is marked
//!   with a [`MARKER`] file naming its kind; marked with that kind, the files an earlier run left
//!   there under the command's naming are removed first (so it holds this run's only); holding
//!   anything else unmarked, or marked as another kind of folder (a synthetic clip's frames are
//!   not rendered frames), it is refused, and nothing in it is touched. [`check_folder`] asks
//!   the same before a run, so that a run is not made in vain.

use std::path::{Path, PathBuf};

/// The file that marks a folder as one vsph filled.
pub const MARKER: &str = ".vsph-output";

/// A path a command would write clashes with one it reads or writes.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum OutputError {
    #[error("{what} {} is {other} {} itself; give another path", path.display(), other_path.display())]
    Same { what: String, path: PathBuf, other: String, other_path: PathBuf },
    #[error("{what} {} is inside {other} {}; give a path outside it", path.display(), other_path.display())]
    Inside { what: String, path: PathBuf, other: String, other_path: PathBuf },
    #[error(
        "{} holds files vsph did not write (e.g. {}); give a new or empty folder (vsph fills only folders it made, marked by {MARKER})",
        dir.display(), example
    )]
    Foreign { dir: PathBuf, example: String },
    #[error("{} holds a vsph {found} (its {MARKER} says so), not {wanted}; give another folder", dir.display())]
    OtherKind { dir: PathBuf, found: String, wanted: String },
    #[error("{} is a file, not a folder; give another path", .0.display())]
    NotAFolder(PathBuf),
    #[error("cannot prepare the folder {}: {message}", dir.display())]
    Io { dir: PathBuf, message: String },
}

/// `p` made absolute through its nearest existing ancestor (so a path still to be written
/// compares with one that exists), with symbolic links resolved where they exist.
fn resolved(p: &Path) -> PathBuf {
    if let Ok(c) = std::fs::canonicalize(p) {
        return c;
    }
    let absolute = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let mut tail = Vec::new();
    let mut head = absolute.as_path();
    while let Some(parent) = head.parent() {
        tail.push(head.file_name().map(PathBuf::from).unwrap_or_default());
        if let Ok(c) = std::fs::canonicalize(parent) {
            return tail.iter().rev().fold(c, |acc, t| acc.join(t));
        }
        head = parent;
    }
    absolute
}

/// Whether `a` and `b` are one existing file (device and inode on Unix).
fn same_inode(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt as _;
        if let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return ma.dev() == mb.dev() && ma.ino() == mb.ino();
        }
    }
    let _ = (a, b);
    false
}

/// Checks the paths a command writes (`writes`, each named as the user gave it, e.g.
/// `"--out"`) against those it reads (`reads`) and against each other (see the module doc).
pub fn check_paths(reads: &[(&str, &Path)], writes: &[(&str, &Path)]) -> Result<(), OutputError> {
    let clash = |(what, path): (&str, &Path), (other, other_path): (&str, &Path), other_read: bool| {
        let (a, b) = (resolved(path), resolved(other_path));
        if a == b || same_inode(path, other_path) {
            return Err(OutputError::Same {
                what: what.into(),
                path: path.into(),
                other: other.into(),
                other_path: other_path.into(),
            });
        }
        if a.starts_with(&b) && other_path.is_dir() {
            return Err(OutputError::Inside {
                what: what.into(),
                path: path.into(),
                other: other.into(),
                other_path: other_path.into(),
            });
        }
        // A file read inside a folder written (the folder's files may be replaced).
        if other_read && b.starts_with(&a) {
            return Err(OutputError::Inside {
                what: other.into(),
                path: other_path.into(),
                other: what.into(),
                other_path: path.into(),
            });
        }
        Ok(())
    };
    for (i, &w) in writes.iter().enumerate() {
        for &r in reads {
            clash(w, r, true)?;
        }
        for &o in &writes[i + 1..] {
            clash(w, o, false)?;
        }
    }
    Ok(())
}

/// The kind a [`MARKER`] file names (its first line).
fn marked_kind(dir: &Path) -> Option<String> {
    let text = std::fs::read_to_string(dir.join(MARKER)).ok()?;
    Some(text.lines().next().unwrap_or("").trim().to_string())
}

/// Whether `dir` may be filled as a folder of `kind` ([`own_folder`]), without touching it.
pub fn check_folder(dir: &Path, kind: &str) -> Result<(), OutputError> {
    if dir.exists() && !dir.is_dir() {
        return Err(OutputError::NotAFolder(dir.to_path_buf()));
    }
    if !dir.exists() {
        return Ok(());
    }
    let io = |e: std::io::Error| OutputError::Io { dir: dir.to_path_buf(), message: e.to_string() };
    match marked_kind(dir) {
        Some(found) if found == kind => Ok(()),
        Some(found) => Err(OutputError::OtherKind { dir: dir.to_path_buf(), found, wanted: kind.to_string() }),
        None => {
            let mut names: Vec<String> = std::fs::read_dir(dir)
                .map_err(io)?
                .map(|e| e.map(|e| e.file_name().to_string_lossy().into_owned()))
                .collect::<Result<_, _>>()
                .map_err(io)?;
            names.sort();
            match names.first() {
                Some(example) => Err(OutputError::Foreign { dir: dir.to_path_buf(), example: example.clone() }),
                None => Ok(()),
            }
        }
    }
}

/// Makes `dir` ready for a command's files of `kind` (see the module doc): `ours` says which
/// names the command writes there.
pub fn own_folder(dir: &Path, kind: &str, ours: impl Fn(&str) -> bool) -> Result<(), OutputError> {
    check_folder(dir, kind)?;
    let io = |e: std::io::Error| OutputError::Io { dir: dir.to_path_buf(), message: e.to_string() };
    std::fs::create_dir_all(dir).map_err(io)?;
    if marked_kind(dir).is_none() {
        let note = "A folder vsph writes: its files of this kind may be replaced by the next run.";
        std::fs::write(dir.join(MARKER), format!("{kind}\n{note}\n")).map_err(io)?;
        return Ok(());
    }
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let path = entry.map_err(io)?.path();
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        if name != MARKER && ours(&name) && path.is_file() {
            std::fs::remove_file(&path).map_err(io)?;
        }
    }
    Ok(())
}

/// The kinds of folder vsph fills.
pub mod kind {
    pub const FRAMES: &str = "rendered frames";
    pub const VIDEO: &str = "video frames";
    pub const MESHES: &str = "meshes";
    pub const REPORT: &str = "report";
    pub const CLIP: &str = "synthetic clip";
    pub const SWEEP: &str = "sweep";
}

/// Whether `name` is `<prefix><digits><suffix>`.
pub fn numbered(name: &str, prefix: &str, suffix: &str) -> bool {
    name.strip_prefix(prefix)
        .and_then(|n| n.strip_suffix(suffix))
        .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("vsph-outputs-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_write_over_a_read_a_link_or_another_write_is_refused() {
        let dir = scratch("paths");
        let input = dir.join("in.mcap");
        std::fs::write(&input, b"x").unwrap();
        let link = dir.join("link.mcap");
        std::fs::hard_link(&input, &link).unwrap();
        let reads = [("--input", input.as_path())];
        assert!(matches!(check_paths(&reads, &[("--out", &input)]), Err(OutputError::Same { .. })));
        assert!(matches!(check_paths(&reads, &[("--out", &link)]), Err(OutputError::Same { .. })));
        // Spelled another way: ./dir/../dir/in.mcap.
        let odd = dir.join("..").join(dir.file_name().unwrap()).join("in.mcap");
        assert!(matches!(check_paths(&reads, &[("--out", &odd)]), Err(OutputError::Same { .. })));
        let out = dir.join("out.mcap");
        assert!(matches!(
            check_paths(&reads, &[("--out", &out), ("--rerun", &out)]),
            Err(OutputError::Same { what, other, .. }) if what == "--out" && other == "--rerun"
        ));
        // A folder written that holds the input; a file written inside a folder read.
        assert!(matches!(check_paths(&reads, &[("frames", &dir)]), Err(OutputError::Inside { .. })));
        assert!(matches!(check_paths(&[("--input", &dir)], &[("--out", &out)]), Err(OutputError::Inside { .. })));
        assert_eq!(check_paths(&reads, &[("--out", &out), ("--rerun", &dir.join("out.rrd"))]), Ok(()));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_folder_of_someone_elses_files_is_left_alone() {
        let dir = scratch("folder");
        let frames = dir.join("frames");
        std::fs::create_dir_all(&frames).unwrap();
        std::fs::write(frames.join("frame_000001.png"), b"theirs").unwrap();
        let ours = |n: &str| numbered(n, "frame_", ".png");
        assert!(matches!(own_folder(&frames, kind::FRAMES, ours), Err(OutputError::Foreign { .. })));
        assert_eq!(std::fs::read(frames.join("frame_000001.png")).unwrap(), b"theirs");
        // A new folder is marked; marked, the earlier run's files go and others stay.
        let fresh = dir.join("fresh");
        own_folder(&fresh, kind::FRAMES, ours).unwrap();
        std::fs::write(fresh.join("frame_000003.png"), b"old").unwrap();
        std::fs::write(fresh.join("notes.txt"), b"mine").unwrap();
        own_folder(&fresh, kind::FRAMES, ours).unwrap();
        assert!(!fresh.join("frame_000003.png").exists() && fresh.join("notes.txt").exists());
        // Another kind of vsph folder (a synthetic clip's frames are a video, not renders).
        assert!(matches!(own_folder(&fresh, kind::CLIP, ours), Err(OutputError::OtherKind { .. })));
        assert!(fresh.join("notes.txt").exists());
        std::fs::write(dir.join("file"), b"").unwrap();
        assert!(matches!(own_folder(&dir.join("file"), kind::FRAMES, ours), Err(OutputError::NotAFolder(_))));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
