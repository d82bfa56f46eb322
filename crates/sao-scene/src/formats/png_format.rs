//! PNG: 16-bit greyscale depth in (raw values, e.g. TUM's value/5000 metres); 8- or 16-bit
//! greyscale out for values in [0, 1]. Masks may be any 8/16-bit PNG.

use std::io::{BufRead, Seek, SeekFrom, Write};

use image::codecs::png::{PngDecoder, PngEncoder};
use image::{ColorType, ExtendedColorType, ImageDecoder, ImageEncoder, ImageError};

use super::{DepthMap, Format, FormatError, Limits, Mask, PngDepth};

fn from_image(e: ImageError) -> FormatError {
    match e {
        ImageError::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => FormatError::Truncated {
            format: Format::Png,
            detail: io.to_string(),
        },
        ImageError::IoError(io) => FormatError::Io(io),
        ImageError::Unsupported(u) => FormatError::Unsupported {
            format: Format::Png,
            detail: u.to_string(),
        },
        other => {
            let detail = other.to_string();
            // The png crate reports a stream that stops early as a format error.
            if detail.contains("EOF") || detail.contains("end of") || detail.contains("No more") {
                FormatError::Truncated {
                    format: Format::Png,
                    detail,
                }
            } else {
                FormatError::Invalid {
                    format: Format::Png,
                    detail,
                }
            }
        }
    }
}

/// Deflate's largest expansion, output bytes per input byte (the zlib FAQ's 1032:1).
const DEFLATE_MAX_RATIO: u64 = 1032;

/// Opens a decoder and checks the claimed size before any pixel buffer exists: against the
/// limits, and against what the rest of the stream could decompress to, so that a header
/// that claims more than the file holds allocates nothing.
fn open<R: BufRead + Seek>(mut reader: R, limits: &Limits) -> Result<PngDecoder<R>, FormatError> {
    let start = reader.stream_position()?;
    let len = reader.seek(SeekFrom::End(0))?.saturating_sub(start);
    reader.seek(SeekFrom::Start(start))?;
    let mut il = image::Limits::default();
    // The pixel buffer is ours; the decoder's own working memory stays bounded too.
    il.max_alloc = limits.max_bytes.map(|b| b.max(64 << 20));
    let decoder = PngDecoder::with_limits(reader, il).map_err(|e| match e {
        ImageError::Limits(_) => FormatError::Invalid {
            format: Format::Png,
            detail: "header claims an image too large to decode".into(),
        },
        other => from_image(other),
    })?;
    let (w, h) = decoder.dimensions();
    limits.check(w as u64, h as u64)?;
    if decoder.total_bytes() > len.saturating_mul(DEFLATE_MAX_RATIO) {
        return Err(FormatError::Truncated {
            format: Format::Png,
            detail: format!(
                "{len} bytes cannot hold the {w}x{h} image the header claims ({} bytes of pixels)",
                decoder.total_bytes()
            ),
        });
    }
    Ok(decoder)
}

fn pixels<R: BufRead + Seek>(decoder: PngDecoder<R>) -> Result<Vec<u8>, FormatError> {
    let n = usize::try_from(decoder.total_bytes()).map_err(|_| FormatError::Invalid {
        format: Format::Png,
        detail: "image too large for this machine".into(),
    })?;
    let mut buf = vec![0u8; n];
    decoder.read_image(&mut buf).map_err(from_image)?;
    Ok(buf)
}

pub(crate) fn decode<R: BufRead + Seek>(reader: &mut R, limits: &Limits) -> Result<DepthMap, FormatError> {
    let decoder = open(reader, limits)?;
    let (w, h) = decoder.dimensions();
    let color = decoder.color_type();
    if color != ColorType::L16 {
        let why = if color.bytes_per_pixel() == color.channel_count() {
            " (8 bits is too coarse for depth)"
        } else if color.channel_count() > 1 {
            " (one channel: its value, not a colour or an alpha beside it)"
        } else {
            ""
        };
        return Err(FormatError::Unsupported {
            format: Format::Png,
            detail: format!("{color:?} image; a depth PNG must be 16-bit greyscale{why}"),
        });
    }
    let buf = pixels(decoder)?;
    // image hands out 16-bit samples in native byte order.
    let data = buf
        .chunks_exact(2)
        .map(|b| u16::from_ne_bytes([b[0], b[1]]) as f32)
        .collect();
    Ok(DepthMap {
        width: w as usize,
        height: h as usize,
        data,
    })
}

pub(crate) fn decode_mask<R: BufRead + Seek>(reader: &mut R, limits: &Limits) -> Result<Mask, FormatError> {
    let decoder = open(reader, limits)?;
    let (w, h) = decoder.dimensions();
    let color = decoder.color_type();
    let channels = color.channel_count() as usize;
    let sample = (color.bytes_per_pixel() as usize) / channels;
    if sample != 1 && sample != 2 {
        return Err(FormatError::Unsupported {
            format: Format::Png,
            detail: format!("{color:?} mask; want 8 or 16 bits per sample"),
        });
    }
    let buf = pixels(decoder)?;
    let keep = buf
        .chunks_exact(channels * sample)
        .map(|px| px[..sample].iter().any(|&b| b != 0))
        .collect();
    Ok(Mask {
        width: w as usize,
        height: h as usize,
        keep,
    })
}

fn too_large(image: &DepthMap) -> FormatError {
    FormatError::TooLarge {
        width: image.width as u64,
        height: image.height as u64,
        limit: None,
    }
}

pub(crate) fn encode<W: Write>(writer: &mut W, image: &DepthMap, depth: PngDepth) -> Result<(), FormatError> {
    let w = u32::try_from(image.width).map_err(|_| too_large(image))?;
    let h = u32::try_from(image.height).map_err(|_| too_large(image))?;
    let unorm = |v: f32, max: f32| (v.clamp(0.0, 1.0) * max).round();
    let encoder = PngEncoder::new(writer);
    let result = match depth {
        PngDepth::Eight => {
            let buf: Vec<u8> = image.data.iter().map(|&v| unorm(v, 255.0) as u8).collect();
            encoder.write_image(&buf, w, h, ExtendedColorType::L8)
        }
        PngDepth::Sixteen => {
            let buf: Vec<u8> = image
                .data
                .iter()
                .flat_map(|&v| (unorm(v, 65535.0) as u16).to_ne_bytes())
                .collect();
            encoder.write_image(&buf, w, h, ExtendedColorType::L16)
        }
    };
    result.map_err(from_image)
}

/// Writes an 8-bit RGB image (`3·width·height` bytes), e.g. a shaded picture or a heat map.
pub fn encode_rgb8<W: Write>(writer: &mut W, width: u32, height: u32, rgb: &[u8]) -> Result<(), FormatError> {
    if rgb.len() as u64 != 3 * width as u64 * height as u64 {
        return Err(FormatError::LengthMismatch {
            width: width as usize,
            height: height as usize,
            len: rgb.len() / 3,
        });
    }
    PngEncoder::new(writer)
        .write_image(rgb, width, height, ExtendedColorType::Rgb8)
        .map_err(from_image)
}
