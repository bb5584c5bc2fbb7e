//! `voltrack track IN1 IN2 ... --out PARENT`: several takes, one after another,
//! each into `PARENT/<take name>`; a failing take is reported and the rest go on.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use anyhow::{Result, bail};

use super::track::{TrackArgs, ensure_writable};

/// Runs `voltrack track`: one take as before (`--out` is its result folder),
/// or a batch when more than one input is given.
pub fn run(args: &TrackArgs) -> Result<()> {
    if args.more_inputs.is_empty() {
        return super::track::run(args);
    }
    let inputs: Vec<PathBuf> = std::iter::once(args.input.clone())
        .chain(args.more_inputs.iter().cloned())
        .collect();
    let names = result_names(&inputs);
    ensure_writable(&args.out)?;
    let total = inputs.len();
    let mut failed: Vec<(PathBuf, anyhow::Error)> = Vec::new();
    for (i, (input, name)) in inputs.iter().zip(&names).enumerate() {
        let out = args.out.join(name);
        println!(
            "take {}/{total}: {} -> {}",
            i + 1,
            input.display(),
            out.display()
        );
        let existed = out.exists();
        let take = TrackArgs {
            input: input.clone(),
            more_inputs: Vec::new(),
            out: out.clone(),
            progress_label: Some(format!("{name} ({}/{total})", i + 1)),
            ..args.clone()
        };
        if let Err(error) = super::track::run(&take) {
            eprintln!(
                "error: take {}/{total} {} failed: {error:#}",
                i + 1,
                input.display()
            );
            // The writers rename complete files into place, so a take that
            // failed wrote nothing of its own; drop the folder it made.
            if !existed {
                let _ = std::fs::remove_dir_all(&out);
            }
            failed.push((input.clone(), error));
        }
    }
    println!(
        "batch: {} of {total} takes tracked into {}",
        total - failed.len(),
        args.out.display()
    );
    if !failed.is_empty() {
        let list: Vec<String> = failed
            .iter()
            .map(|(input, _)| input.display().to_string())
            .collect();
        bail!(
            "{} of {total} takes failed: {}",
            failed.len(),
            list.join(", ")
        );
    }
    Ok(())
}

/// The folder a take lives in: the input folder itself, or the folder that
/// holds the input file or glob.
#[must_use]
pub fn take_folder(input: &Path) -> PathBuf {
    if input.is_dir() {
        return input.to_owned();
    }
    match input.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent.to_owned(),
        _ => PathBuf::from("."),
    }
}

fn is_glob(input: &Path) -> bool {
    input
        .file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.contains(['*', '?', '[']))
}

/// A take's name: its folder's name for a folder or a glob, the file's stem
/// for an archive (`take3.abc` -> `take3`).
#[must_use]
pub fn take_name(input: &Path) -> String {
    let named = if input.is_dir() || is_glob(input) {
        let folder = if input.is_dir() {
            input.to_owned()
        } else {
            take_folder(input)
        };
        let folder = std::fs::canonicalize(&folder).unwrap_or(folder);
        folder.file_name().map(|n| n.to_string_lossy().into_owned())
    } else {
        input.file_stem().map(|n| n.to_string_lossy().into_owned())
    };
    named
        .filter(|n| !n.is_empty())
        .unwrap_or_else(|| "take".to_owned())
}

/// One result folder name per input, in order. Takes that share a name
/// (`a/take1/` and `b/take1/`) all get a numbered suffix in the order given
/// (`take1-1`, `take1-2`), so no take's results pass for another's.
#[must_use]
pub fn result_names(inputs: &[PathBuf]) -> Vec<String> {
    let bases: Vec<String> = inputs.iter().map(|i| take_name(i)).collect();
    let mut counts: HashMap<&str, usize> = HashMap::new();
    for base in &bases {
        *counts.entry(base.as_str()).or_default() += 1;
    }
    let unique: HashSet<&str> = counts
        .iter()
        .filter(|&(_, &n)| n == 1)
        .map(|(&b, _)| b)
        .collect();
    let mut used: HashSet<String> = HashSet::new();
    let mut next: HashMap<&str, usize> = HashMap::new();
    bases
        .iter()
        .map(|base| {
            if unique.contains(base.as_str()) {
                used.insert(base.clone());
                return base.clone();
            }
            let k = next.entry(base.as_str()).or_insert(0);
            loop {
                *k += 1;
                let name = format!("{base}-{k}");
                if !unique.contains(name.as_str()) && used.insert(name.clone()) {
                    return name;
                }
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn takes_are_named_after_their_folder_or_file_stem() {
        assert_eq!(take_name(Path::new("captures/take3.abc")), "take3");
        assert_eq!(take_name(Path::new("captures/take4/f_*.obj")), "take4");
        let dir = tempfile::tempdir().unwrap();
        let take = dir.path().join("walk");
        std::fs::create_dir(&take).unwrap();
        assert_eq!(take_name(&take), "walk");
        assert_eq!(take_name(&take.join(".")), "walk");
    }

    #[test]
    fn colliding_names_are_all_numbered_in_order() {
        let inputs: Vec<PathBuf> = ["a/take1.abc", "walk.abc", "b/take1.abc", "take1-1.abc"]
            .iter()
            .map(PathBuf::from)
            .collect();
        assert_eq!(
            result_names(&inputs),
            ["take1-2", "walk", "take1-3", "take1-1"]
        );
    }
}
