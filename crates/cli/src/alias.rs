//! No input is ever an output: before any work, every file a command would write is compared
//! with every file it reads, and with every other file it writes, by identity (device and
//! inode, links followed; a file that does not exist yet by its resolved folder and name).
//! A match is refused (exit 2) with both names, so `reseq parse walk.bvh -o walk.bvh` or
//! `reseq run out/resequenced.bvh -o out` never replaces the clip it reads.

use crate::args::Command;
use anyhow::{bail, Result};
use std::path::{Path, PathBuf};

/// Every file name a run writes into its folder, or removes there as a previous run's
/// (distances.art or neighbours.art, output.art).
pub fn run_files() -> Vec<&'static str> {
    let mut names: Vec<&str> = crate::report::OUTPUT_FILES.to_vec();
    names.push(crate::report::NEIGHBOURS_FILE);
    names.push(crate::report::POSTPROCESS_FILE);
    names
}

/// The files `reseq plot` writes into its folder.
pub const PLOT_FILES: [&str; 4] =
    ["embedding.svg", "embedding.png", "residual_variance.svg", "residual_variance.png"];

/// The artifacts render and plot read from a run folder.
pub const RUN_INPUTS: [&str; 6] =
    ["motion.art", "path.art", "output.art", "graph.art", "embedding.art", "report.json"];

/// What a file is, for comparing two paths.
#[derive(Debug, PartialEq, Eq)]
enum Id {
    /// An existing file: its device and inode.
    Inode(u64, u64),
    /// A file that does not exist yet: its folder resolved, and its name.
    Path(PathBuf),
}

#[cfg(unix)]
fn inode(m: &std::fs::Metadata) -> Id {
    use std::os::unix::fs::MetadataExt;
    Id::Inode(m.dev(), m.ino())
}

#[cfg(not(unix))]
fn inode(_: &std::fs::Metadata) -> Id {
    Id::Path(PathBuf::new())
}

fn identity(p: &Path) -> Option<Id> {
    if let Ok(m) = std::fs::metadata(p) {
        if cfg!(unix) {
            return Some(inode(&m));
        }
        return std::fs::canonicalize(p).ok().map(Id::Path);
    }
    // Not there (or a dangling link): where it would be created.
    let at = crate::safe_io::resolve_links(p).ok()?;
    let name = at.file_name()?.to_owned();
    let parent = match at.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let parent = std::fs::canonicalize(&parent)
        .or_else(|_| std::env::current_dir().map(|d| d.join(&parent)))
        .ok()?;
    Some(Id::Path(parent.join(name)))
}

/// One file a command reads or writes, and how to name it in a message.
struct Named {
    path: PathBuf,
    what: String,
}

fn file(path: &Path, what: &str) -> Named {
    Named { path: path.to_path_buf(), what: format!("{what} {}", path.display()) }
}

/// The files of a folder output, each named through the folder.
fn in_folder(dir: &Path, names: &[&str], flag: &str) -> Vec<Named> {
    names
        .iter()
        .map(|n| {
            let path = dir.join(n);
            let what = format!("{flag} {} (its {n})", dir.display());
            Named { path, what }
        })
        .collect()
}

fn inputs(c: &Command) -> Vec<Named> {
    use Command as C;
    let clips = |paths: &[PathBuf]| -> Vec<Named> {
        paths.iter().filter(|p| !crate::stdin::is_stdin(p)).map(|p| file(p, "the input")).collect()
    };
    let run_folder = |dir: &Path| -> Vec<Named> {
        if dir.is_dir() {
            RUN_INPUTS
                .iter()
                .map(|n| dir.join(n))
                .filter(|p| p.exists())
                .map(|p| file(&p, "the input"))
                .collect()
        } else {
            vec![file(dir, "the input")]
        }
    };
    let arts = |paths: &[Option<&PathBuf>]| -> Vec<Named> {
        paths.iter().flatten().map(|p| file(p, "the input")).collect()
    };
    match c {
        C::Run(a) => clips(&a.clips),
        C::Parse(a) => clips(&a.clips),
        C::MinK(a) => clips(&a.clips),
        C::Tangent(a) => arts(&[Some(&a.motion)]),
        C::Metric(a) => arts(&[Some(&a.motion), Some(&a.tangent)]),
        C::Graph(a) => arts(&[Some(&a.distances)]),
        C::Geodesic(a) => arts(&[Some(&a.graph)]),
        C::Mds(a) => arts(&[Some(&a.geodesics)]),
        C::Sequence(a) => arts(&[Some(&a.graph), Some(&a.embedding), a.motion.as_ref()]),
        C::Postprocess(a) => arts(&[Some(&a.motion), Some(&a.path)]),
        C::WriteBvh(a) => arts(&[Some(&a.motion), a.path.as_ref()]),
        C::Export(a) => arts(&[Some(&a.artifact)]),
        C::Inspect(a) => arts(&[Some(&a.artifact)]),
        C::Quality(a) => clips(std::slice::from_ref(&a.clip)),
        C::Render(a) if crate::stdin::is_stdin(&a.input) => vec![],
        C::Render(a) => run_folder(&a.input),
        C::Plot(a) => run_folder(&a.run),
        C::Demo(_) | C::Man(_) | C::Completions(_) => vec![],
    }
}

fn outputs(c: &Command) -> Vec<Named> {
    use Command as C;
    let one = |p: &Path| vec![file(p, "the output")];
    match c {
        C::Run(a) => in_folder(&a.out, &run_files(), "the output folder"),
        C::Demo(a) => in_folder(&a.out, &run_files(), "the output folder"),
        C::Parse(a) => one(&a.out),
        C::Tangent(a) => one(&a.out),
        C::Metric(a) => one(&a.out),
        C::Graph(a) => one(&a.out),
        C::Geodesic(a) => one(&a.out),
        C::Mds(a) => one(&a.out),
        C::Sequence(a) => one(&a.out),
        C::Postprocess(a) => one(&a.out),
        C::WriteBvh(a) => one(&a.out),
        C::Export(a) => one(&a.out),
        C::Render(a) => {
            let mut outs: Vec<Named> = a.out.iter().map(|p| file(p, "-o")).collect();
            if a.out.is_none() && a.sheet.is_none() && a.input.is_dir() {
                outs.push(file(&a.input.join("preview.gif"), "the preview"));
            }
            outs.extend(a.sheet.iter().map(|p| file(p, "--sheet")));
            outs
        }
        C::Plot(a) => in_folder(a.out.as_ref().unwrap_or(&a.run), &PLOT_FILES, "the plot folder"),
        C::Man(a) => a.out.iter().map(|p| file(p, "the output")).collect(),
        C::MinK(_) | C::Inspect(_) | C::Quality(_) | C::Completions(_) => vec![],
    }
}

/// Refuses a command whose outputs include one of its inputs, or one file twice.
pub fn check(c: &Command) -> Result<()> {
    let outs: Vec<(Named, Option<Id>)> = outputs(c)
        .into_iter()
        .map(|n| {
            let id = identity(&n.path);
            (n, id)
        })
        .collect();
    if outs.is_empty() {
        return Ok(());
    }
    for input in inputs(c) {
        let Some(id) = identity(&input.path) else { continue };
        if let Some((out, _)) = outs.iter().find(|(_, o)| o.as_ref() == Some(&id)) {
            bail!(
                "{} is {}: reseq would replace the file it reads (the input would be lost); \
                 choose another output",
                out.what,
                input.what
            );
        }
    }
    for (i, (a, ida)) in outs.iter().enumerate() {
        let Some(ida) = ida else { continue };
        if let Some((b, _)) = outs[i + 1..].iter().find(|(_, idb)| idb.as_ref() == Some(ida)) {
            bail!(
                "{} and {} are the same file: the second would replace the first; give two \
                 different names",
                a.what,
                b.what
            );
        }
    }
    Ok(())
}
