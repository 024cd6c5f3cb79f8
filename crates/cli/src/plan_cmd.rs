//! The `infogive plan` command around [`crate::problem`]: reading the problem (a file or
//! stdin, bounded and checked), and writing the plan to `--out` without ever replacing
//! anything but a regular file, through a temporary sibling and a rename.

use crate::error::bad_input;
use crate::problem::{MAX_PROBLEM_BYTES, solve_json};
use anyhow::{Context, Result};
use std::fs;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

/// `infogive plan PROBLEM [--out FILE]`: checks `--out` first, then reads, solves and writes
/// the plan (stdout without `--out`).
pub fn plan_command(problem: &Path, out: Option<&Path>) -> Result<()> {
    // `--out -` is stdout, as the problem `-` is stdin.
    let out = out.filter(|o| o.as_os_str() != "-");
    let target = out.map(|o| check_out(o, problem)).transpose()?;
    let text = read_problem(problem)?;
    let plan = solve_json(&text)?;
    let json = serde_json::to_string_pretty(&plan)? + "\n";
    match target {
        Some(target) => target.write(json.as_bytes()),
        None => {
            let mut stdout = std::io::stdout().lock();
            stdout.write_all(json.as_bytes())?;
            stdout.flush()?;
            Ok(())
        }
    }
}

/// Reads the problem from a file or, for `-`, stdin (see [`read_problem_from`]).
fn read_problem(problem: &Path) -> Result<String> {
    if problem.as_os_str() == "-" {
        return read_problem_from(std::io::stdin().lock(), "the problem from stdin");
    }
    let what = problem.display().to_string();
    let meta = fs::metadata(problem).map_err(|e| bad_input(format!("reading {what}: {e}")))?;
    if meta.is_dir() {
        return Err(bad_input(format!(
            "reading {what}: is a directory, allowed: a JSON file, or - for stdin"
        )));
    }
    let file = fs::File::open(problem).map_err(|e| bad_input(format!("reading {what}: {e}")))?;
    read_problem_from(file, &what)
}

/// Reads a problem's text: at most [`MAX_PROBLEM_BYTES`], UTF-8. Every failure (an I/O error
/// such as reading a directory, too many bytes, invalid UTF-8) is bad input naming `what`
/// and the reason.
pub fn read_problem_from(reader: impl Read, what: &str) -> Result<String> {
    read_capped(reader, what, MAX_PROBLEM_BYTES)
}

fn read_capped(reader: impl Read, what: &str, cap: u64) -> Result<String> {
    let mut bytes = Vec::new();
    reader
        .take(cap.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| bad_input(format!("reading {what}: {e}")))?;
    if bytes.len() as u64 > cap {
        return Err(bad_input(format!(
            "reading {what}: more than {cap} bytes, allowed: at most {cap} bytes"
        )));
    }
    String::from_utf8(bytes)
        .map_err(|e| bad_input(format!("reading {what}: not valid UTF-8 ({e})")))
}

/// Where `--out` writes: a regular file to replace, or a new file in an existing directory.
#[derive(Debug)]
struct OutTarget {
    /// The file to write (a symbolic link's target when `--out` is a link to a regular file).
    path: PathBuf,
    /// The file there now, if any (its permissions are kept).
    existing: Option<fs::Metadata>,
}

/// The temporary sibling of `path`: `<name>.tmp` beside it, or `<name>.<n>.tmp` when that
/// is taken, created new so that nothing already there is overwritten.
fn create_temporary(path: &Path) -> std::io::Result<(PathBuf, fs::File)> {
    let name = path.file_name().unwrap_or_default().to_string_lossy();
    let mut last = None;
    for n in 0..100u32 {
        let tmp = if n == 0 {
            path.with_file_name(format!("{name}.tmp"))
        } else {
            path.with_file_name(format!("{name}.{n}.tmp"))
        };
        match fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
        {
            Ok(f) => return Ok((tmp, f)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => last = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(last.unwrap_or_else(|| std::io::Error::other("no free temporary name")))
}

/// Checks `--out` before any planning: it must be a regular file (or a symbolic link to
/// one) or a new name in an existing directory, writable, and not the problem file itself.
fn check_out(out: &Path, problem: &Path) -> Result<OutTarget> {
    let bad = |why: String| bad_input(format!("--out {}: {why}", out.display()));
    let allowed = "allowed: a regular file or a new file in an existing directory";
    let trailing_slash = out.as_os_str().as_encoded_bytes().last() == Some(&b'/');
    if out.as_os_str().is_empty() || out.file_name().is_none() || trailing_slash {
        return Err(bad(format!("does not name a file, {allowed}")));
    }
    let (path, existing) = match fs::symlink_metadata(out) {
        Ok(m) if m.is_file() => (out.to_path_buf(), Some(m)),
        Ok(m) if m.is_dir() => return Err(bad(format!("is a directory, {allowed}"))),
        Ok(m) if m.file_type().is_symlink() => match fs::metadata(out) {
            Ok(t) if t.is_file() => {
                let resolved = fs::canonicalize(out).map_err(|e| bad(e.to_string()))?;
                (resolved, Some(t))
            }
            Ok(t) if t.is_dir() => {
                return Err(bad(format!("is a symbolic link to a directory, {allowed}")));
            }
            Ok(_) => {
                return Err(bad(format!(
                    "is a symbolic link to a device, FIFO or socket, {allowed}"
                )));
            }
            Err(e) => return Err(bad(format!("is a dangling symbolic link ({e}), {allowed}"))),
        },
        Ok(_) => {
            return Err(bad(format!(
                "is a device, FIFO or socket, not a regular file, {allowed}"
            )));
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let parent = match out.parent() {
                Some(p) if !p.as_os_str().is_empty() => p,
                _ => Path::new("."),
            };
            match fs::metadata(parent) {
                Ok(m) if m.is_dir() => (out.to_path_buf(), None),
                Ok(_) => {
                    return Err(bad(format!(
                        "{} is not a directory, {allowed}",
                        parent.display()
                    )));
                }
                Err(e) => {
                    return Err(bad(format!(
                        "directory {} does not exist or cannot be reached ({e}), {allowed}",
                        parent.display()
                    )));
                }
            }
        }
        Err(e) => return Err(bad(format!("{e}, {allowed}"))),
    };
    if existing.is_some()
        && problem.as_os_str() != "-"
        && let (Ok(a), Ok(b)) = (fs::canonicalize(&path), fs::canonicalize(problem))
        && a == b
    {
        return Err(bad(
            "is the problem file itself; writing the plan would replace the problem".into(),
        ));
    }
    // Can a file be created beside it? Found now, not after planning.
    let (tmp, file) = create_temporary(&path).map_err(|e| {
        bad(format!(
            "cannot create a file in its directory ({e}), allowed: a writable directory"
        ))
    })?;
    drop(file);
    let _ = fs::remove_file(&tmp);
    Ok(OutTarget { path, existing })
}

impl OutTarget {
    /// Writes through a new temporary sibling and a rename, so no half-written file ever
    /// stands at the path; the temporary is removed if anything fails.
    fn write(&self, bytes: &[u8]) -> Result<()> {
        let (tmp, mut file) = create_temporary(&self.path)
            .with_context(|| format!("writing {}", self.path.display()))?;
        let written = (|| {
            file.write_all(bytes)?;
            if let Some(m) = &self.existing {
                file.set_permissions(m.permissions())?;
                #[cfg(unix)]
                {
                    use std::os::unix::fs::MetadataExt;
                    // Best effort: only root may give the file back to another owner.
                    let _ = std::os::unix::fs::fchown(&file, Some(m.uid()), Some(m.gid()));
                }
            }
            file.sync_all()?;
            drop(file);
            fs::rename(&tmp, &self.path)
        })();
        written.map_err(|e| {
            let _ = fs::remove_file(&tmp);
            anyhow::anyhow!("writing {}: {e}", self.path.display())
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reading_stops_at_the_cap_and_says_so() {
        let err = read_capped(std::io::repeat(b' ').take(11), "input", 10).unwrap_err();
        assert_eq!(crate::error::exit_code(&err), 2);
        assert!(format!("{err:#}").contains("at most 10 bytes"), "{err:#}");
        assert_eq!(read_capped(&b"{}"[..], "input", 10).unwrap(), "{}");
    }

    #[test]
    fn a_failed_write_leaves_no_temporary_behind() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("taken");
        fs::create_dir(&dir).unwrap();
        fs::write(dir.join("keep"), "x").unwrap();
        // The rename onto a non-empty directory fails after the temporary was written.
        let target = OutTarget {
            path: dir.clone(),
            existing: None,
        };
        assert!(target.write(b"{}\n").is_err());
        let names: Vec<_> = fs::read_dir(tmp.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("taken")]);
        assert_eq!(fs::read_to_string(dir.join("keep")).unwrap(), "x");
    }
}
