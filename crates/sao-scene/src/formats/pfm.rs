//! Portable float map: `Pf` greyscale, the scale's sign gives the byte order (negative =
//! little-endian), rows stored bottom to top.

use std::io::{BufRead, Write};

use super::{read_chunked, DepthMap, Format, FormatError, Limits};

/// Longest header accepted, bytes ("Pf", two sizes, a scale and separators).
const MAX_HEADER: usize = 256;

fn invalid(detail: impl Into<String>) -> FormatError {
    FormatError::Invalid {
        format: Format::Pfm,
        detail: detail.into(),
    }
}

/// Reads one whitespace-delimited token and the single whitespace byte that ends it, which
/// it returns beside the token.
fn token<R: BufRead>(reader: &mut R, used: &mut usize, what: &str) -> Result<(String, u8), FormatError> {
    let mut tok = Vec::new();
    let mut byte = [0u8; 1];
    loop {
        if *used >= MAX_HEADER {
            return Err(invalid(format!("header longer than {MAX_HEADER} bytes")));
        }
        if reader.read(&mut byte)? == 0 {
            return Err(FormatError::Truncated {
                format: Format::Pfm,
                detail: format!("file ends in the header, before the {what}"),
            });
        }
        *used += 1;
        let b = byte[0];
        if b.is_ascii_whitespace() {
            if tok.is_empty() {
                continue;
            }
            return Ok((String::from_utf8_lossy(&tok).into_owned(), b));
        }
        if !b.is_ascii_graphic() {
            return Err(invalid(format!("non-text byte 0x{b:02x} in the header")));
        }
        tok.push(b);
    }
}

pub(crate) fn decode<R: BufRead>(reader: &mut R, limits: &Limits) -> Result<DepthMap, FormatError> {
    let mut used = 0;
    let (magic, end) = token(reader, &mut used, "magic")?;
    // A header written in a text mode that ends lines with CR LF (its first line tells).
    let crlf = end == b'\r' && reader.fill_buf()?.first() == Some(&b'\n');
    match magic.as_str() {
        "Pf" => {}
        "PF" => {
            return Err(FormatError::Unsupported {
                format: Format::Pfm,
                detail: "colour PFM (PF); depth needs greyscale (Pf)".into(),
            })
        }
        _ => return Err(invalid(format!("magic is {magic:?}, want \"Pf\""))),
    }
    let mut size = |what: &str| -> Result<u64, FormatError> {
        let (t, _) = token(reader, &mut used, what)?;
        t.parse::<u64>()
            .map_err(|_| invalid(format!("{what} {t:?} is not a whole number")))
    };
    let width = size("width")?;
    let height = size("height")?;
    let (t, end) = token(reader, &mut used, "scale")?;
    // Its last line ends in two bytes then: the LF is not the first byte of the pixels.
    if crlf && end == b'\r' && reader.fill_buf()?.first() == Some(&b'\n') {
        reader.consume(1);
    }
    let scale: f64 = t
        .parse()
        .map_err(|_| invalid(format!("scale {t:?} is not a number")))?;
    if scale == 0.0 || !scale.is_finite() {
        return Err(invalid(format!("scale is {t}, must be non-zero and finite")));
    }
    let little = scale < 0.0;
    limits.check(width, height)?;
    let (w, h) = (width as usize, height as usize);
    let bytes = read_chunked(reader, w * h * 4, Format::Pfm, "pixel data")?;
    let mut data = vec![0f32; w * h];
    // File row r (0 = bottom) is image row h − 1 − r.
    for (r, row) in bytes.chunks_exact(w * 4).enumerate() {
        let out = &mut data[(h - 1 - r) * w..(h - r) * w];
        for (o, b) in out.iter_mut().zip(row.chunks_exact(4)) {
            let b = [b[0], b[1], b[2], b[3]];
            *o = if little {
                f32::from_le_bytes(b)
            } else {
                f32::from_be_bytes(b)
            };
        }
    }
    Ok(DepthMap {
        width: w,
        height: h,
        data,
    })
}

pub(crate) fn encode<W: Write>(writer: &mut W, image: &DepthMap) -> Result<(), FormatError> {
    write!(writer, "Pf\n{} {}\n-1.0\n", image.width, image.height)?;
    let mut row = Vec::with_capacity(image.width * 4);
    for y in (0..image.height).rev() {
        row.clear();
        for v in &image.data[y * image.width..(y + 1) * image.width] {
            row.extend_from_slice(&v.to_le_bytes());
        }
        writer.write_all(&row)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    fn file(header: &str, values: &[f32], big: bool) -> Vec<u8> {
        let mut v = header.as_bytes().to_vec();
        for x in values {
            v.extend_from_slice(&if big { x.to_be_bytes() } else { x.to_le_bytes() });
        }
        v
    }

    #[test]
    fn both_byte_orders_and_bottom_to_top_rows() {
        // 2×2: file rows bottom first: [3, 4] then [1, 2] → image rows [1, 2], [3, 4].
        let vals = [3.0, 4.0, 1.0, 2.0];
        for (header, big) in [("Pf\n2 2\n-1.0\n", false), ("Pf\n2 2\n1.0\n", true)] {
            let bytes = file(header, &vals, big);
            let img = decode(&mut Cursor::new(bytes), &Limits::default()).unwrap();
            assert_eq!(img.data, [1.0, 2.0, 3.0, 4.0]);
        }
        // Any whitespace between header fields.
        let bytes = file("Pf 2\t2\r\n-0.5 ", &vals, false);
        assert!(decode(&mut Cursor::new(bytes), &Limits::default()).is_ok());
        // A header written with CR LF line ends: the last LF belongs to the header, not to
        // the pixels (which would otherwise all be shifted by a byte).
        let bytes = file("Pf\r\n2 2\r\n-1.0\r\n", &vals, false);
        let img = decode(&mut Cursor::new(bytes), &Limits::default()).unwrap();
        assert_eq!(img.data, [1.0, 2.0, 3.0, 4.0]);
        // Elsewhere a CR ends the header as any whitespace byte does, even before a pixel
        // byte of 0x0a.
        let mut bytes = b"Pf\n1 1\n-1.0\r".to_vec();
        bytes.extend_from_slice(&f32::from_le_bytes([0x0a, 0, 0x80, 0x3f]).to_le_bytes());
        let img = decode(&mut Cursor::new(bytes), &Limits::default()).unwrap();
        assert_eq!(img.data, [f32::from_le_bytes([0x0a, 0, 0x80, 0x3f])]);
    }

    #[test]
    fn bad_headers_are_named() {
        let cases: [(&[u8], &str); 7] = [
            (b"P6\n2 2\n-1\n", "invalid PFM file: magic is \"P6\", want \"Pf\""),
            (b"PF\n2 2\n-1\n", "unsupported PFM file: colour PFM (PF)"),
            (
                b"Pf\nx 2\n-1\n",
                "invalid PFM file: width \"x\" is not a whole number",
            ),
            (b"Pf\n2 2\n0\n", "invalid PFM file: scale is 0"),
            (
                b"Pf\n2 2\n",
                "truncated PFM file: file ends in the header, before the scale",
            ),
            (
                b"Pf\n2 2\n-1\n\0\0",
                "truncated PFM file: pixel data: expected 16 bytes, found 2",
            ),
            (
                b"Pf\n4000000000 4000000000\n-1\n",
                "image of 4000000000x4000000000 pixels exceeds the memory limit",
            ),
        ];
        for (bytes, want) in cases {
            let e = decode(&mut Cursor::new(bytes), &Limits::default()).unwrap_err();
            assert!(e.to_string().starts_with(want), "{e} vs {want}");
        }
        let long = format!("Pf\n{}", "1".repeat(400));
        assert!(decode(&mut Cursor::new(long), &Limits::default())
            .unwrap_err()
            .to_string()
            .contains("header longer"));
    }
}
