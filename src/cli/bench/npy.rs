//! NumPy `.npy` arrays (format versions 1.0–3.0, as NEP 1 specifies them): the peers' data sets
//! that `vsph bench sor | icp | surface` read. Little-endian or byte-order-free numbers (`<f8`,
//! `<f4`, `<i8`, `<i4`, `|u1`, `|b1`) in C order, returned as f64 with their shape. The header
//! is checked against the data before anything is read from it. (The `.npy` crates on crates.io
//! parse the header with a Python-literal grammar that brings a dozen crates; these arrays need
//! three keys.)

use std::path::{Path, PathBuf};

/// An array: its shape and its values in C order.
#[derive(Clone, Debug, PartialEq)]
pub struct Npy {
    pub shape: Vec<usize>,
    pub values: Vec<f64>,
}

#[derive(Debug, thiserror::Error)]
pub enum NpyError {
    #[error("cannot read {}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: {problem}", path.display())]
    Format { path: PathBuf, problem: String },
}

/// Reads the `.npy` file at `path`.
pub fn read(path: &Path) -> Result<Npy, NpyError> {
    let bytes = std::fs::read(path).map_err(|source| NpyError::Read { path: path.to_path_buf(), source })?;
    parse(&bytes).map_err(|problem| NpyError::Format { path: path.to_path_buf(), problem })
}

/// Parses a whole `.npy` file.
pub fn parse(bytes: &[u8]) -> Result<Npy, String> {
    let magic = b"\x93NUMPY";
    if bytes.len() < 10 || &bytes[..6] != magic {
        return Err("is not a .npy file (no \\x93NUMPY magic)".into());
    }
    let (header_start, header_len): (usize, usize) = match bytes[6] {
        1 => (10, usize::from(u16::from_le_bytes([bytes[8], bytes[9]]))),
        2 | 3 if bytes.len() >= 12 => (12, u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize),
        v => return Err(format!("has .npy format version {v}, which is not 1, 2 or 3")),
    };
    let header = bytes
        .get(header_start..header_start.saturating_add(header_len))
        .ok_or_else(|| format!("declares a {header_len}-byte header but holds {} bytes", bytes.len()))?;
    let header = std::str::from_utf8(header).map_err(|_| "has a header that is not text".to_string())?;
    let descr = quoted_value(header, "descr")?;
    if value_of(header, "fortran_order")?.starts_with("True") {
        return Err("is in Fortran order; only C-order arrays are read".into());
    }
    let shape = shape_of(header)?;
    let (size, decode): (usize, fn(&[u8]) -> f64) = match descr {
        "<f8" => (8, |c| f64::from_le_bytes(c.try_into().expect("8 bytes"))),
        "<f4" => (4, |c| f64::from(f32::from_le_bytes(c.try_into().expect("4 bytes")))),
        "<i8" => (8, |c| i64::from_le_bytes(c.try_into().expect("8 bytes")) as f64),
        "<i4" => (4, |c| f64::from(i32::from_le_bytes(c.try_into().expect("4 bytes")))),
        "|u1" | "|b1" => (1, |c| f64::from(c[0])),
        other => return Err(format!("holds `{other}` values; <f8, <f4, <i8, <i4, |u1 and |b1 are read")),
    };
    let count = shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d)).ok_or("has a shape that overflows")?;
    let data = &bytes[header_start + header_len..];
    if count.checked_mul(size) != Some(data.len()) {
        return Err(format!("has shape {shape:?} of `{descr}` ({count} values) but {} data bytes", data.len()));
    }
    Ok(Npy { shape, values: data.chunks_exact(size).map(decode).collect() })
}

/// The text after `'key':` in the header dictionary, up to its end.
fn value_of<'a>(header: &'a str, key: &str) -> Result<&'a str, String> {
    let at = header.find(&format!("'{key}'")).ok_or_else(|| format!("has no `{key}` in its header"))?;
    let rest = &header[at + key.len() + 2..];
    Ok(rest
        .trim_start()
        .strip_prefix(':')
        .ok_or_else(|| format!("has a malformed `{key}` in its header"))?
        .trim_start())
}

fn quoted_value<'a>(header: &'a str, key: &str) -> Result<&'a str, String> {
    let v = value_of(header, key)?;
    let inner = v.strip_prefix('\'').ok_or_else(|| format!("has an unquoted `{key}`"))?;
    inner.split('\'').next().ok_or_else(|| format!("has an unterminated `{key}`"))
}

fn shape_of(header: &str) -> Result<Vec<usize>, String> {
    let v = value_of(header, "shape")?;
    let inner = v.strip_prefix('(').and_then(|s| s.split(')').next()).ok_or("has a malformed shape")?;
    inner
        .split(',')
        .map(str::trim)
        .filter(|d| !d.is_empty())
        .map(|d| d.parse().map_err(|_| format!("has a malformed shape dimension `{d}`")))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A version-1.0 file as NEP 1 lays it out: magic, version, header length, a dictionary
    /// padded with spaces and ended by a newline so that the data start at a multiple of 64.
    fn npy_v1(dict: &str, data: &[u8]) -> Vec<u8> {
        let mut header = dict.to_string();
        while !(10 + header.len() + 1).is_multiple_of(64) {
            header.push(' ');
        }
        header.push('\n');
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend_from_slice(&(header.len() as u16).to_le_bytes());
        out.extend_from_slice(header.as_bytes());
        out.extend_from_slice(data);
        out
    }

    #[test]
    fn reads_float_and_bool_arrays_with_their_shape() {
        let values = [1.5f64, -2.0, 3.25, 4.0, 5.0, 6.0];
        let data: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let a = parse(&npy_v1("{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }", &data)).unwrap();
        assert_eq!(a, Npy { shape: vec![2, 3], values: values.to_vec() });
        let b = parse(&npy_v1("{'descr': '|b1', 'fortran_order': False, 'shape': (3,), }", &[1, 0, 1])).unwrap();
        assert_eq!(b, Npy { shape: vec![3], values: vec![1.0, 0.0, 1.0] });
        // Version 2.0: a 4-byte header length.
        let v1 = npy_v1("{'descr': '<i4', 'fortran_order': False, 'shape': (2,), }", &[7, 0, 0, 0, 255, 255, 255, 255]);
        let mut v2 = b"\x93NUMPY\x02\x00".to_vec();
        v2.extend_from_slice(&u32::from(u16::from_le_bytes([v1[8], v1[9]])).to_le_bytes());
        v2.extend_from_slice(&v1[10..]);
        assert_eq!(parse(&v2).unwrap().values, vec![7.0, -1.0]);
    }

    #[test]
    fn a_header_that_does_not_fit_its_data_is_refused() {
        let dict = |shape: &str| format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {shape}, }}");
        let e = parse(&npy_v1(&dict("(2, 3)"), &[0; 40])).unwrap_err();
        assert_eq!(e, "has shape [2, 3] of `<f8` (6 values) but 40 data bytes");
        let e = parse(&npy_v1(&dict("(4294967296, 4294967296, 4294967296)"), &[])).unwrap_err();
        assert_eq!(e, "has a shape that overflows");
        let mut cut = npy_v1(&dict("(1,)"), &[0; 8]);
        cut.truncate(20);
        assert!(parse(&cut).unwrap_err().starts_with("declares a 118-byte header"));
        let fortran = "{'descr': '<f8', 'fortran_order': True, 'shape': (1,), }";
        assert!(parse(&npy_v1(fortran, &[0; 8])).unwrap_err().contains("Fortran order"));
        assert!(parse(b"PK\x03\x04 not numpy").unwrap_err().contains("not a .npy file"));
    }
}
