//! `reseq export`: what an artifact holds, as .npy (numpy) or as CSV with a header row.
//!
//! The matrices (features, distances, geodesics, embedding, motion channels) export to both;
//! in CSV each row starts with the motion frame it belongs to (column `frame`), so that rows
//! stay labelled where nodes are not frames (`--keep-largest`, landmarks). The lists
//! (neighbours, graph, path) are tables of mixed frame numbers and distances: CSV only.

use crate::args::{ExportArgs, ExportFormat};
use anyhow::{bail, Result};
use reseq_artifacts::{self as artifacts, ArtifactKind};
use std::fmt::Write as _;

/// A dense row-major f64 matrix from an artifact, with its CSV labels.
struct Matrix {
    rows: usize,
    cols: usize,
    values: Vec<f64>,
    /// The motion frame of each row.
    row_frames: Vec<usize>,
    /// The name of each column.
    columns: Vec<String>,
}

/// What an artifact exports as.
enum Export {
    Matrix(Matrix),
    /// A CSV table already rendered (header included), and its row count.
    Table {
        csv: String,
        rows: usize,
        what: &'static str,
    },
}

/// Frame numbers as column names (`0`, `1`, ...).
fn frame_columns(frames: &[usize]) -> Vec<String> {
    frames.iter().map(usize::to_string).collect()
}

/// `Joint.Channel` for every channel of a motion row, in row order.
fn channel_columns(skeleton: &artifacts::Skeleton) -> Vec<String> {
    skeleton
        .joints
        .iter()
        .flat_map(|j| j.channels.iter().map(move |c| format!("{}.{}", j.name, c.name())))
        .collect()
}

/// One CSV cell: quoted when it holds a comma, a quote or a line break (RFC 4180), so that a
/// joint named `a,b` still makes one column.
fn cell(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_owned()
    }
}

fn contents(bytes: &[u8], name: &str) -> Result<Export> {
    let wrap = |p| artifacts::ArtifactError { path: name.to_owned(), problem: p };
    // The prefix names the kind; `decode` then checks the checksum and the payload once.
    Ok(match artifacts::kind_of(bytes).map_err(wrap)? {
        ArtifactKind::Tangent => {
            let (_, t, _) = artifacts::decode::<artifacts::Tangent>(bytes).map_err(wrap)?;
            let columns = (0..t.dim).map(|i| format!("f{i}")).collect();
            Export::Matrix(Matrix {
                rows: t.frames,
                cols: t.dim,
                row_frames: (0..t.frames).collect(),
                values: t.values,
                columns,
            })
        }
        ArtifactKind::Distances => {
            let (_, d, _) = artifacts::decode::<artifacts::Distances>(bytes).map_err(wrap)?;
            let frames: Vec<usize> = (0..d.frames).collect();
            Export::Matrix(Matrix {
                rows: d.frames,
                cols: d.frames,
                columns: frame_columns(&frames),
                row_frames: frames,
                values: d.values,
            })
        }
        ArtifactKind::Geodesics => {
            let (_, g, _) = artifacts::decode::<artifacts::Geodesics>(bytes).map_err(wrap)?;
            let row_frames = match &g.sources {
                None => g.frames.clone(),
                Some(s) => s.iter().map(|&node| g.frames[node]).collect(),
            };
            Export::Matrix(Matrix {
                rows: g.rows(),
                cols: g.nodes(),
                columns: frame_columns(&g.frames),
                row_frames,
                values: g.values,
            })
        }
        ArtifactKind::Embedding => {
            let (_, e, _) = artifacts::decode::<artifacts::Embedding>(bytes).map_err(wrap)?;
            Export::Matrix(Matrix {
                rows: e.nodes(),
                cols: e.dims,
                columns: (1..=e.dims).map(|i| format!("x{i}")).collect(),
                row_frames: e.frames,
                values: e.coords,
            })
        }
        ArtifactKind::Motion => {
            let (_, m, _) = artifacts::decode::<artifacts::Motion>(bytes).map_err(wrap)?;
            Export::Matrix(Matrix {
                rows: m.frames,
                cols: m.skeleton.channel_count(),
                columns: channel_columns(&m.skeleton),
                row_frames: (0..m.frames).collect(),
                values: m.channels,
            })
        }
        ArtifactKind::Neighbours => {
            let (_, n, _) = artifacts::decode::<artifacts::Neighbours>(bytes).map_err(wrap)?;
            let (csv, rows) = neighbours_csv(&n);
            Export::Table { csv, rows, what: "neighbour rows" }
        }
        ArtifactKind::Graph => {
            let (_, g, _) = artifacts::decode::<artifacts::Graph>(bytes).map_err(wrap)?;
            let (csv, rows) = graph_csv(&g);
            Export::Table { csv, rows, what: "edges" }
        }
        ArtifactKind::Path => {
            let (_, p, _) = artifacts::decode::<artifacts::Path>(bytes).map_err(wrap)?;
            let (csv, rows) = path_csv(&p);
            Export::Table { csv, rows, what: "path frames" }
        }
    })
}

/// The format asked for, or else the one `-o`'s extension names, or else the kind's own
/// (.npy for a matrix, CSV for a table).
fn format_for(a: &ExportArgs, matrix: bool) -> ExportFormat {
    let by_name = a.out.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    a.format.unwrap_or(match by_name.as_deref() {
        Some("csv") => ExportFormat::Csv,
        Some("npy") => ExportFormat::Npy,
        _ if matrix => ExportFormat::Npy,
        _ => ExportFormat::Csv,
    })
}

pub fn export(a: &ExportArgs) -> Result<()> {
    let bytes = artifacts::read_bytes(&a.artifact)?;
    let name = a.artifact.display().to_string();
    let export = contents(&bytes, &name)?;
    let (out, summary) = match (&export, format_for(a, matches!(export, Export::Matrix(_)))) {
        (Export::Matrix(m), ExportFormat::Npy) => (npy(m), format!("{} x {}", m.rows, m.cols)),
        (Export::Matrix(m), ExportFormat::Csv) => {
            (matrix_csv(m).into_bytes(), format!("{} x {}", m.rows, m.cols))
        }
        (Export::Table { csv, rows, what }, ExportFormat::Csv) => {
            (csv.clone().into_bytes(), format!("{rows} {what}"))
        }
        (Export::Table { .. }, ExportFormat::Npy) => bail!(
            "{name}: a {} artifact is a table of frame numbers and distances, not one matrix; \
             export it with --format csv",
            artifacts::kind_of(&bytes).map_or_else(|_| "list".to_owned(), |k| k.to_string())
        ),
    };
    crate::safe_io::write_file(&a.out, &out)?;
    say!("wrote {} ({summary})", a.out.display());
    Ok(())
}

/// NumPy .npy version 1.0: magic, header dict padded to a multiple of 64 bytes, raw `<f8`.
fn npy(m: &Matrix) -> Vec<u8> {
    let mut dict =
        format!("{{'descr': '<f8', 'fortran_order': False, 'shape': ({}, {}), }}", m.rows, m.cols);
    let unpadded = 6 + 2 + 2 + dict.len() + 1;
    dict.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    dict.push('\n');
    let mut out = Vec::with_capacity(10 + dict.len() + m.values.len() * 8);
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    for v in &m.values {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// The header `frame,<columns>` and one row per matrix row, its frame first. Numbers are
/// Rust's shortest round-trip form, which Python's `float()` reads back exactly.
fn matrix_csv(m: &Matrix) -> String {
    let mut s = String::with_capacity(m.values.len() * 12 + m.columns.len() * 8);
    s.push_str("frame");
    for c in &m.columns {
        s.push(',');
        s.push_str(&cell(c));
    }
    s.push('\n');
    for (r, frame) in m.row_frames.iter().enumerate().take(m.rows) {
        let _ = write!(s, "{frame}");
        for v in &m.values[r * m.cols..(r + 1) * m.cols] {
            let _ = write!(s, ",{v}");
        }
        s.push('\n');
    }
    s
}

/// One row per kept neighbour: the frame, the neighbour's rank (1 = nearest), the
/// neighbour's frame and their distance.
fn neighbours_csv(n: &artifacts::Neighbours) -> (String, usize) {
    let mut s = String::from("frame,rank,neighbour,distance\n");
    for i in 0..n.frames {
        for (rank, (j, d)) in n.row(i).iter().zip(n.row_distances(i)).enumerate() {
            let _ = writeln!(s, "{i},{},{j},{d}", rank + 1);
        }
    }
    (s, n.frames * n.k)
}

/// The graph's undirected edges once each (the lower node first), as motion frames.
fn graph_csv(g: &artifacts::Graph) -> (String, usize) {
    let mut s = String::from("from_frame,to_frame,weight\n");
    let mut rows = 0;
    for a in 0..g.nodes() {
        for (b, w) in g.edges(a) {
            // Each undirected edge is stored in both rows; a directed one (a -> b only) is
            // written from its own row whichever way it points.
            let reverse_stored = g.edges(b).any(|(c, _)| c == a);
            if a < b || !reverse_stored {
                let _ = writeln!(s, "{},{},{w}", g.frames[a], g.frames[b]);
                rows += 1;
            }
        }
    }
    (s, rows)
}

/// One row per output frame: its index in playback order and the motion frame played.
fn path_csv(p: &artifacts::Path) -> (String, usize) {
    let mut s = String::from("index,frame\n");
    for (i, f) in p.frames.iter().enumerate() {
        let _ = writeln!(s, "{i},{f}");
    }
    (s, p.frames.len())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn matrix() -> Matrix {
        Matrix {
            rows: 2,
            cols: 3,
            values: vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
            row_frames: vec![3, 7],
            columns: vec!["x1".into(), "a,b".into(), "x3".into()],
        }
    }

    #[test]
    fn npy_header_is_aligned_and_data_follows() {
        let m = matrix();
        let b = npy(&m);
        let hlen = u16::from_le_bytes([b[8], b[9]]) as usize;
        assert_eq!((10 + hlen) % 64, 0);
        assert_eq!(b.len(), 10 + hlen + 48);
        assert_eq!(&b[10 + hlen..10 + hlen + 8], &1.0f64.to_le_bytes());
        assert!(String::from_utf8_lossy(&b[10..10 + hlen]).contains("'shape': (2, 3)"));
    }

    #[test]
    fn csv_has_a_header_and_each_row_its_frame() {
        assert_eq!(matrix_csv(&matrix()), "frame,x1,\"a,b\",x3\n3,1,2,3\n7,4,5,6\n");
    }

    #[test]
    fn motion_columns_are_joint_dot_channel() {
        use artifacts::{Channel, Joint, Skeleton};
        let joint = |name: &str, channels: Vec<Channel>| Joint {
            name: name.into(),
            parent: None,
            offset: [0.0; 3],
            channels,
            end_site: None,
        };
        let sk = Skeleton {
            joints: vec![
                joint("Hips", vec![Channel::Xposition, Channel::Zrotation]),
                joint("Chest", vec![Channel::Yrotation]),
            ],
        };
        assert_eq!(channel_columns(&sk), ["Hips.Xposition", "Hips.Zrotation", "Chest.Yrotation"]);
    }

    #[test]
    fn tables_have_their_headers() {
        let p = artifacts::Path {
            frames: vec![4, 5, 9],
            waypoints: vec![4, 9],
            cost: 1.0,
            jumps: 1,
            total_frames: 10,
            notes: vec![],
        };
        assert_eq!(path_csv(&p), ("index,frame\n0,4\n1,5\n2,9\n".to_owned(), 3));
    }
}
