//! NumPy `.npy` (format versions 1–3): a 2-D array of `f2`, `f4`, `f8` or `u2` in either
//! byte order and C or Fortran order, read as f32; written as 2-D little-endian `<f4`. Axes
//! of length 1 around the two are accepted, since ML depth models write (1, H, W),
//! (1, 1, H, W) or (H, W, 1).

use std::io::{BufRead, Write};

use super::{read_chunked, DepthMap, Format, FormatError, Limits};

const MAGIC: &[u8] = b"\x93NUMPY";
/// Longest header dictionary accepted, bytes; real ones are under 128.
const MAX_HEADER: usize = 64 * 1024;

fn invalid(detail: impl Into<String>) -> FormatError {
    FormatError::Invalid {
        format: Format::Npy,
        detail: detail.into(),
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Dtype {
    F2,
    F4,
    F8,
    U2,
}

impl Dtype {
    fn size(self) -> usize {
        match self {
            Dtype::F2 => 2,
            Dtype::F4 => 4,
            Dtype::F8 => 8,
            Dtype::U2 => 2,
        }
    }
}

/// The value of `'key':` in a Python dict literal, up to the matching `,` or `}` at depth 0.
fn dict_value<'a>(header: &'a str, key: &str) -> Result<&'a str, FormatError> {
    let pat_single = format!("'{key}'");
    let pat_double = format!("\"{key}\"");
    let start = header
        .find(&pat_single)
        .map(|i| i + pat_single.len())
        .or_else(|| header.find(&pat_double).map(|i| i + pat_double.len()))
        .ok_or_else(|| invalid(format!("header has no '{key}'")))?;
    let rest = header[start..].trim_start();
    let rest = rest
        .strip_prefix(':')
        .ok_or_else(|| invalid(format!("header's '{key}' has no value")))?
        .trim_start();
    let mut depth = 0i32;
    for (i, c) in rest.char_indices() {
        match c {
            '(' | '[' => depth += 1,
            ')' | ']' => depth -= 1,
            ',' | '}' if depth == 0 => return Ok(rest[..i].trim()),
            _ => {}
        }
        if depth < 0 {
            break;
        }
    }
    Err(invalid(format!("header's '{key}' value is not terminated")))
}

pub(crate) fn decode<R: BufRead>(reader: &mut R, limits: &Limits) -> Result<DepthMap, FormatError> {
    let pre = read_chunked(reader, 8, Format::Npy, "magic and version")?;
    if &pre[..6] != MAGIC {
        return Err(invalid("magic is not \\x93NUMPY"));
    }
    let major = pre[6];
    let header_len = match major {
        1 => {
            let b = read_chunked(reader, 2, Format::Npy, "header length")?;
            u16::from_le_bytes([b[0], b[1]]) as usize
        }
        2 | 3 => {
            let b = read_chunked(reader, 4, Format::Npy, "header length")?;
            u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize
        }
        v => {
            return Err(FormatError::Unsupported {
                format: Format::Npy,
                detail: format!("format version {v}.{}", pre[7]),
            })
        }
    };
    if header_len > MAX_HEADER {
        return Err(invalid(format!(
            "header of {header_len} bytes is longer than {MAX_HEADER}"
        )));
    }
    let raw = read_chunked(reader, header_len, Format::Npy, "header")?;
    let header = std::str::from_utf8(&raw).map_err(|_| invalid("header is not text"))?;
    let descr = dict_value(header, "descr")?.trim_matches(|c| c == '\'' || c == '"');
    let (little, dtype) = {
        // Checked: a version 3 (UTF-8) header may start descr with a multi-byte character.
        let (order, code) = descr.split_at_checked(1).unwrap_or(("", descr));
        let little = match order {
            "<" => true,
            ">" => false,
            "|" | "=" => cfg!(target_endian = "little"),
            _ => return Err(invalid(format!("dtype {descr:?} has no byte order"))),
        };
        let dtype = match code {
            "f2" => Dtype::F2,
            "f4" => Dtype::F4,
            "f8" => Dtype::F8,
            "u2" => Dtype::U2,
            _ => {
                return Err(FormatError::Unsupported {
                    format: Format::Npy,
                    detail: format!("dtype {descr:?}; want f2, f4, f8 or u2"),
                })
            }
        };
        (little, dtype)
    };
    let fortran = match dict_value(header, "fortran_order")? {
        "False" => false,
        "True" => true,
        v => return Err(invalid(format!("fortran_order is {v:?}"))),
    };
    let shape_text = dict_value(header, "shape")?;
    let inner = shape_text
        .strip_prefix('(')
        .and_then(|s| s.strip_suffix(')'))
        .ok_or_else(|| invalid(format!("shape {shape_text:?} is not a tuple")))?;
    let dims = inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse::<u64>()
                .map_err(|_| invalid(format!("shape {shape_text:?} has a bad dimension {s:?}")))
        })
        .collect::<Result<Vec<u64>, _>>()?;
    // Axes of length 1 before and after (height, width) hold nothing: (1, H, W), (H, W, 1).
    let mut core = &dims[..];
    while core.len() > 2 && core[0] == 1 {
        core = &core[1..];
    }
    while core.len() > 2 && core[core.len() - 1] == 1 {
        core = &core[..core.len() - 1];
    }
    let &[height, width] = core else {
        return Err(FormatError::Unsupported {
            format: Format::Npy,
            detail: format!(
                "shape {shape_text}; want (height, width), with axes of length 1 around them at most"
            ),
        });
    };
    limits.check(width, height)?;
    let (w, h) = (width as usize, height as usize);
    let n = w * h;
    let size = dtype.size();
    let bytes = read_chunked(reader, n * size, Format::Npy, "array data")?;
    let mut data = vec![0f32; n];
    for (i, b) in bytes.chunks_exact(size).enumerate() {
        let v = match (dtype, little) {
            (Dtype::F2, true) => half::f16::from_le_bytes([b[0], b[1]]).to_f32(),
            (Dtype::F2, false) => half::f16::from_be_bytes([b[0], b[1]]).to_f32(),
            (Dtype::F4, true) => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            (Dtype::F4, false) => f32::from_be_bytes([b[0], b[1], b[2], b[3]]),
            (Dtype::F8, _) => {
                let a = [b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]];
                (if little {
                    f64::from_le_bytes(a)
                } else {
                    f64::from_be_bytes(a)
                }) as f32
            }
            (Dtype::U2, true) => u16::from_le_bytes([b[0], b[1]]) as f32,
            (Dtype::U2, false) => u16::from_be_bytes([b[0], b[1]]) as f32,
        };
        // Fortran order stores column by column.
        let at = if fortran { (i % h) * w + i / h } else { i };
        data[at] = v;
    }
    Ok(DepthMap {
        width: w,
        height: h,
        data,
    })
}

pub(crate) fn encode<W: Write>(writer: &mut W, image: &DepthMap) -> Result<(), FormatError> {
    let mut dict = format!(
        "{{'descr': '<f4', 'fortran_order': False, 'shape': ({}, {}), }}",
        image.height, image.width
    );
    // Magic (6) + version (2) + length (2) + dict + '\n' is padded to a multiple of 64.
    let unpadded = 10 + dict.len() + 1;
    dict.push_str(&" ".repeat(unpadded.next_multiple_of(64) - unpadded));
    dict.push('\n');
    let len = u16::try_from(dict.len()).map_err(|_| invalid("header too long for version 1"))?;
    writer.write_all(MAGIC)?;
    writer.write_all(&[1, 0])?;
    writer.write_all(&len.to_le_bytes())?;
    writer.write_all(dict.as_bytes())?;
    let mut buf = Vec::with_capacity(image.data.len().min(1 << 18) * 4);
    for chunk in image.data.chunks(1 << 18) {
        buf.clear();
        for v in chunk {
            buf.extend_from_slice(&v.to_le_bytes());
        }
        writer.write_all(&buf)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    fn npy(dict: &str, body: &[u8]) -> Vec<u8> {
        let mut v = MAGIC.to_vec();
        v.extend_from_slice(&[1, 0]);
        v.extend_from_slice(&(dict.len() as u16).to_le_bytes());
        v.extend_from_slice(dict.as_bytes());
        v.extend_from_slice(body);
        v
    }

    #[test]
    fn dtypes_orders_and_layouts() {
        let f8: Vec<u8> = [1.5f64, 2.5, 3.5, 4.5, 5.5, 6.5]
            .iter()
            .flat_map(|v| v.to_be_bytes())
            .collect();
        let d = "{'descr': '>f8', 'fortran_order': False, 'shape': (2, 3), }\n";
        let img = decode(&mut Cursor::new(npy(d, &f8)), &Limits::default()).unwrap();
        assert_eq!((img.width, img.height), (3, 2));
        assert_eq!(img.data, [1.5, 2.5, 3.5, 4.5, 5.5, 6.5]);

        let u2: Vec<u8> = [1u16, 2, 3, 4, 5, 6]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let d = "{'descr': '<u2', 'fortran_order': True, 'shape': (2, 3, 1), }\n";
        let img = decode(&mut Cursor::new(npy(d, &u2)), &Limits::default()).unwrap();
        // Column-major: columns [1, 2], [3, 4], [5, 6].
        assert_eq!(img.data, [1.0, 3.0, 5.0, 2.0, 4.0, 6.0]);
    }

    #[test]
    fn written_headers_are_aligned() {
        let img = DepthMap::new(3, 2, vec![0.0; 6]).unwrap();
        let mut out = Vec::new();
        encode(&mut out, &img).unwrap();
        assert_eq!((out.len() - 24) % 64, 0);
        assert_eq!(out[..6], *MAGIC);
    }

    #[test]
    fn bad_headers_are_named() {
        let cases = [
            (
                "{'descr': '<i8', 'fortran_order': False, 'shape': (2, 2), }",
                "dtype \"<i8\"",
            ),
            (
                "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 2, 2), }",
                "shape (2, 2, 2)",
            ),
            (
                "{'descr': '<f4', 'fortran_order': False, 'shape': (2,), }",
                "shape (2,)",
            ),
            (
                "{'descr': '<f4', 'fortran_order': False }",
                "header has no 'shape'",
            ),
            (
                "{'descr': '<f4', 'fortran_order': Maybe, 'shape': (2, 2), }",
                "fortran_order",
            ),
            (
                "{'descr': '<f4', 'fortran_order': False, 'shape': (2, x), }",
                "bad dimension",
            ),
            (
                "{'descr': '<f4', 'fortran_order': False, 'shape': (99999999, 99999999), }",
                "exceeds the memory limit",
            ),
            (
                "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 2), }",
                "truncated NPY file",
            ),
        ];
        for (dict, want) in cases {
            let e = decode(&mut Cursor::new(npy(dict, &[0; 3])), &Limits::default()).unwrap_err();
            assert!(e.to_string().contains(want), "{e} vs {want}");
        }
    }
}
