//! `reseq export`: the matrix an artifact holds, as .npy (numpy) or .csv.

use crate::args::{ExportArgs, ExportFormat};
use anyhow::{bail, Result};
use reseq_artifacts::{self as artifacts, ArtifactKind};

/// A dense row-major f64 matrix borrowed from an artifact.
struct Matrix {
    rows: usize,
    cols: usize,
    values: Vec<f64>,
}

pub fn export(a: &ExportArgs) -> Result<()> {
    let bytes = artifacts::read_bytes(&a.artifact)?;
    let name = a.artifact.display().to_string();
    let wrap = |p| artifacts::ArtifactError { path: name.clone(), problem: p };
    // The prefix names the kind; `decode` then checks the checksum and the payload once.
    let m = match artifacts::kind_of(&bytes).map_err(wrap)? {
        ArtifactKind::Tangent => {
            let (_, t, _) = artifacts::decode::<artifacts::Tangent>(&bytes).map_err(wrap)?;
            Matrix { rows: t.frames, cols: t.dim, values: t.values }
        }
        ArtifactKind::Distances => {
            let (_, d, _) = artifacts::decode::<artifacts::Distances>(&bytes).map_err(wrap)?;
            Matrix { rows: d.frames, cols: d.frames, values: d.values }
        }
        ArtifactKind::Geodesics => {
            let (_, g, _) = artifacts::decode::<artifacts::Geodesics>(&bytes).map_err(wrap)?;
            Matrix { rows: g.rows(), cols: g.nodes(), values: g.values }
        }
        ArtifactKind::Embedding => {
            let (_, e, _) = artifacts::decode::<artifacts::Embedding>(&bytes).map_err(wrap)?;
            Matrix { rows: e.nodes(), cols: e.dims, values: e.coords }
        }
        ArtifactKind::Motion => {
            let (_, m, _) = artifacts::decode::<artifacts::Motion>(&bytes).map_err(wrap)?;
            let cols = m.skeleton.channel_count();
            Matrix { rows: m.frames, cols, values: m.channels }
        }
        other => bail!("{name}: a {other} artifact holds no matrix to export (features, distances, geodesics, embedding or motion channels)"),
    };
    let out = match a.format {
        ExportFormat::Npy => npy(&m),
        ExportFormat::Csv => csv(&m).into_bytes(),
    };
    crate::safe_io::write_file(&a.out, &out)?;
    println!("wrote {} ({} x {})", a.out.display(), m.rows, m.cols);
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

fn csv(m: &Matrix) -> String {
    let mut s = String::with_capacity(m.values.len() * 12);
    for r in 0..m.rows {
        let row = &m.values[r * m.cols..(r + 1) * m.cols];
        let cells: Vec<String> = row.iter().map(|v| v.to_string()).collect();
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npy_header_is_aligned_and_data_follows() {
        let m = Matrix { rows: 2, cols: 3, values: vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0] };
        let b = npy(&m);
        let hlen = u16::from_le_bytes([b[8], b[9]]) as usize;
        assert_eq!((10 + hlen) % 64, 0);
        assert_eq!(b.len(), 10 + hlen + 48);
        assert_eq!(&b[10 + hlen..10 + hlen + 8], &1.0f64.to_le_bytes());
        assert!(String::from_utf8_lossy(&b[10..10 + hlen]).contains("'shape': (2, 3)"));
        assert_eq!(csv(&m), "1,2,3\n4,5,6\n");
    }
}
