//! NumPy .npy (format 1.0): little-endian float32, C order, shape (n_theta, n_x).

use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};

/// Writes a 2-D float32 array.
pub fn write_f32(w: &mut dyn Write, shape: (usize, usize), data: &[f32]) -> std::io::Result<()> {
    assert_eq!(shape.0 * shape.1, data.len());
    let dict = format!(
        "{{'descr': '<f4', 'fortran_order': False, 'shape': ({}, {}), }}",
        shape.0, shape.1
    );
    // Magic (6) + version (2) + header length (2) + header, padded with spaces and a
    // newline to a multiple of 64 bytes.
    let unpadded = 10 + dict.len() + 1;
    let pad = (64 - unpadded % 64) % 64;
    let header = format!("{dict}{}\n", " ".repeat(pad));
    w.write_all(b"\x93NUMPY\x01\x00")?;
    w.write_all(&(header.len() as u16).to_le_bytes())?;
    w.write_all(header.as_bytes())?;
    if cfg!(target_endian = "little") {
        // The values are already '<f4' in memory: one write, which a buffered writer
        // passes straight to the file (no copy of 64 MiB at 4096^2).
        return w.write_all(bytemuck::cast_slice(data));
    }
    // Chunks keep memory flat for big grids.
    let mut buf = Vec::with_capacity(1 << 16);
    for chunk in data.chunks(1 << 14) {
        buf.clear();
        for v in chunk {
            buf.extend_from_slice(&v.to_le_bytes());
        }
        w.write_all(&buf)?;
    }
    Ok(())
}

/// Reads a 2-D little-endian float32 .npy written by this module (or numpy.save).
pub fn read_f32(path: &Path) -> Result<((usize, usize), Vec<f32>)> {
    let bad = |m: &str| Error::Format {
        path: path.to_path_buf(),
        message: m.to_string(),
    };
    // The largest grid's cells plus a header; memory is checked by the caller's grid.
    let max = crate::model::grid::MAX_CELLS as u64 * 4 + (1 << 16);
    let bytes = crate::input::read_bytes(path, max)?;
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(bad("not a .npy file"));
    }
    let (hlen, hstart) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 => {
            if bytes.len() < 12 {
                return Err(bad("truncated .npy header"));
            }
            (
                u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
                12,
            )
        }
        _ => return Err(bad("unsupported .npy version")),
    };
    let header = std::str::from_utf8(
        bytes
            .get(hstart..hstart + hlen)
            .ok_or_else(|| bad("truncated .npy header"))?,
    )
    .map_err(|_| bad("bad .npy header"))?;
    if !header.contains("'<f4'") {
        return Err(bad("expected little-endian float32 ('<f4')"));
    }
    if header.contains("'fortran_order': True") {
        return Err(bad("expected C order"));
    }
    let shape_txt = header
        .split("'shape':")
        .nth(1)
        .and_then(|s| s.split(')').next())
        .ok_or_else(|| bad("no shape in .npy header"))?;
    let dims: Vec<usize> = shape_txt
        .trim_start_matches([' ', '('])
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse::<usize>()
                .map_err(|_| bad("bad shape in .npy header"))
        })
        .collect::<Result<_>>()?;
    if dims.len() != 2 {
        return Err(bad("expected a 2-D array"));
    }
    let body = &bytes[hstart + hlen..];
    if body.len() != dims[0] * dims[1] * 4 {
        return Err(bad("data length does not match the shape"));
    }
    let data = body
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    Ok(((dims[0], dims[1]), data))
}

#[cfg(test)]
mod tests {
    #[test]
    fn header_is_aligned_and_round_trips() {
        let data: Vec<f32> = (0..12)
            .map(|v| v as f32 * 0.5)
            .chain([f32::INFINITY])
            .take(12)
            .collect();
        let mut buf = Vec::new();
        super::write_f32(&mut buf, (3, 4), &data).unwrap();
        let hlen = u16::from_le_bytes([buf[8], buf[9]]) as usize;
        assert_eq!((10 + hlen) % 64, 0);
        assert_eq!(buf.len(), 10 + hlen + 48);
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.npy");
        std::fs::write(&p, &buf).unwrap();
        let (shape, back) = super::read_f32(&p).unwrap();
        assert_eq!(shape, (3, 4));
        assert_eq!(back, data);
    }
}
