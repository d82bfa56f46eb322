//! OpenEXR: one channel of the first layer that has `Z`, else a depth layer's `Z` (Blender's
//! multilayer `ViewLayer.Depth.Z`, `depth.Z`), else `R`, else `Y` (f16, f32 or u32 samples,
//! read as f32); written as a single f32 channel, ZIP-compressed.

use std::io::{BufRead, Read, Seek, SeekFrom, Write};

use exr::block::chunk::CompressedBlock;
use exr::block::reader::Reader;
use exr::compression::Compression;
use exr::math::Vec2;
use exr::prelude::{
    AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer, LayerAttributes, ReadChannels, ReadLayers,
    ReadSpecificChannel, SmallVec, WritableImage,
};

use super::{DepthMap, Format, FormatError, Limits, CHUNK_BYTES};

/// How much `name` is wanted as the depth channel (lower is better), or `None`: `Z`, then
/// `Z` of a layer named after depth (`ViewLayer.Depth.Z`; not `Normal.Z` or `Vector.Z`, which
/// renderers write beside it), then `R`, then `Y`.
fn channel_rank(name: &str) -> Option<u8> {
    let depth_z = name
        .strip_suffix(".Z")
        .is_some_and(|layer| layer.to_ascii_lowercase().ends_with("depth"));
    match name {
        "Z" => Some(0),
        _ if depth_z => Some(1),
        "R" => Some(2),
        "Y" => Some(3),
        _ => None,
    }
}

/// The channels of `header` as a short list for an error message.
fn channel_names(header: &exr::meta::header::Header) -> String {
    let names: Vec<String> = header.channels.list.iter().map(|c| c.name.to_string()).collect();
    match names.len() {
        0 => "none".into(),
        n if n <= 8 => names.join(", "),
        n => format!("{}, … ({n} in all)", names[..8].join(", ")),
    }
}

/// What exr says, as `Error::Invalid`, when the file ends before the data it needs.
const EXR_EOF: &str = "reference to missing bytes";

fn from_exr(e: exr::error::Error) -> FormatError {
    use exr::error::Error;
    match e {
        Error::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => FormatError::Truncated {
            format: Format::Exr,
            detail: io.to_string(),
        },
        Error::Io(io) => FormatError::Io(io),
        Error::NotSupported(m) => FormatError::Unsupported {
            format: Format::Exr,
            detail: m.into_owned(),
        },
        Error::Invalid(m) => {
            let detail = m.into_owned();
            // exr turns an UnexpectedEof into this "Invalid"; its "end of file expected"
            // (pedantic only) means the opposite, bytes left over.
            if detail == EXR_EOF {
                FormatError::Truncated {
                    format: Format::Exr,
                    detail: format!("the file ends early ({detail})"),
                }
            } else {
                FormatError::Invalid {
                    format: Format::Exr,
                    detail,
                }
            }
        }
        Error::Aborted => FormatError::Invalid {
            format: Format::Exr,
            detail: "reading was aborted".into(),
        },
    }
}

/// Decoded samples, kept in blocks of [`CHUNK_BYTES`] that exist only once a pixel in them
/// has been decoded: memory follows the pixel data the file holds, not the size its header
/// claims (a short file that claims 512 MiB costs its pixels and a table of 8 bytes per MiB
/// claimed, not 512 MiB).
struct Blocks {
    width: usize,
    blocks: Vec<Option<Box<[f32]>>>,
}

impl Blocks {
    /// Pixels per block.
    const LEN: usize = CHUNK_BYTES / 4;

    fn set(&mut self, x: usize, y: usize, v: f32) {
        let i = y * self.width + x;
        let (b, k) = (i / Blocks::LEN, i % Blocks::LEN);
        if b >= self.blocks.len() {
            self.blocks.resize_with(b + 1, || None);
        }
        self.blocks[b].get_or_insert_with(|| vec![0.0; Blocks::LEN].into_boxed_slice())[k] = v;
    }

    /// The `n` samples, row-major; `None` if the decoder left a block without any pixel.
    fn into_samples(self, n: usize) -> Option<Vec<f32>> {
        if self.blocks.len() != n.div_ceil(Blocks::LEN) {
            return None;
        }
        let mut out = Vec::with_capacity(n);
        for block in self.blocks {
            // Each block is freed as soon as it is copied, so the peak stays near one image.
            out.extend_from_slice(&block?);
        }
        out.truncate(n);
        Some(out)
    }
}

/// `f()`, or an error if exr panics in it: the crate is fuzzed, but a decoder bug must
/// still not take the process down.
fn unpanicked<T>(f: impl FnOnce() -> T) -> Result<T, FormatError> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|_| FormatError::Invalid {
        format: Format::Exr,
        detail: "the EXR decoder failed on this file".into(),
    })
}

/// The most decoded bytes that one stored byte can become under `compression`, or `None`
/// where exr decodes nothing (it refuses the method before allocating).
///
/// Upper bounds, so that no valid file is refused: raw data is as long as its pixels; RLE's
/// two bytes repeat one byte at most 128 times; deflate (ZIP) expands at most 1032:1, and
/// PXR24 widens its deflated 24-bit floats to 32; PIZ's Huffman code repeats a 16-bit value
/// at most 255 times per code of at least 9 bits (about 453:1, bounded here by deflate's);
/// B44 stores a 4x4 block of 32 bytes in 3 at least; DWA deflates RLE data (1032 x 64).
fn max_expansion(compression: Compression) -> Option<usize> {
    use Compression::*;
    match compression {
        Uncompressed => Some(1),
        RLE => Some(64),
        ZIP1 | ZIP16 | PIZ => Some(1032),
        PXR24 => Some(1032 * 4 / 3),
        B44 | B44A => Some(11),
        DWAA(_) | DWAB(_) => Some(1032 * 64),
        HTJ2K32 | HTJ2K256 => None,
    }
}

/// Reads the chunks of `layer` that the decode will read and refuses the file if one is too
/// short to decode to the block of pixels it stands for.
///
/// exr allocates each block's decoded size before it inflates the block, so without this a
/// file of a few hundred bytes whose header claims a very wide image (within [`Limits`])
/// would cost hundreds of MiB for a chunk that cannot hold them (found by the `decode_exr`
/// fuzz target). A chunk is read as it is stored, so this costs the file's bytes, one chunk
/// at a time.
fn check_chunks_hold_their_pixels<R: Read + Seek>(
    chunks: Reader<R>,
    layer: usize,
) -> Result<(), FormatError> {
    let header = chunks.headers()[layer].clone();
    let Some(expansion) = max_expansion(header.compression) else {
        return Ok(());
    };
    // The chunks that the decode below reads: the layer's full-resolution level.
    let wanted = chunks
        .filter_chunks(false, |_, tile, block| {
            block.layer == layer && tile.level_index == Vec2(0, 0)
        })
        .map_err(from_exr)?;
    for chunk in wanted {
        let chunk = chunk.map_err(from_exr)?;
        let stored = match &chunk.compressed_block {
            CompressedBlock::ScanLine(b) => b.compressed_pixels_le.len(),
            CompressedBlock::Tile(b) => b.compressed_pixels_le.len(),
            // The layer is flat; exr refuses deep chunks in it itself.
            CompressedBlock::DeepScanLine(_) | CompressedBlock::DeepTile(_) => continue,
        };
        let tile = header
            .get_block_data_indices(&chunk.compressed_block)
            .map_err(from_exr)?;
        let block = header
            .get_absolute_block_pixel_coordinates(tile)
            .map_err(from_exr)?;
        let needed = block.size.area().saturating_mul(header.channels.bytes_per_pixel);
        if stored.saturating_mul(expansion) < needed {
            return Err(FormatError::Truncated {
                format: Format::Exr,
                detail: format!(
                    "a chunk of {stored} bytes cannot hold the {needed} bytes of its {}x{} \
                     pixels ({} compression)",
                    block.size.width(),
                    block.size.height(),
                    header.compression,
                ),
            });
        }
    }
    Ok(())
}

pub(crate) fn decode<R: BufRead + Seek>(reader: &mut R, limits: &Limits) -> Result<DepthMap, FormatError> {
    let start = reader.stream_position()?;
    // Header first: pick the channel and check the size before any pixel is decoded.
    let chunks = exr::block::read(&mut *reader, false).map_err(from_exr)?;
    let (layer, name, size) = chunks
        .headers()
        .iter()
        .enumerate()
        .filter(|(_, h)| !h.deep)
        .find_map(|(i, h)| {
            let names = h.channels.list.iter().map(|c| c.name.to_string());
            let best = names.filter_map(|n| Some((channel_rank(&n)?, n))).min();
            best.map(|(_, name)| (i, name, h.layer_size))
        })
        .ok_or_else(|| FormatError::Unsupported {
            format: Format::Exr,
            detail: format!(
                "no flat layer has a Z, depth Z (such as ViewLayer.Depth.Z), R or Y channel (channels: {})",
                chunks.headers().first().map_or("none".into(), channel_names)
            ),
        })?;
    limits.check(size.width() as u64, size.height() as u64)?;
    unpanicked(|| check_chunks_hold_their_pixels(chunks, layer))??;
    reader.seek(SeekFrom::Start(start))?;
    let read = || {
        exr::prelude::read()
            .no_deep_data()
            .largest_resolution_level()
            .specific_channels()
            .required(name.as_str())
            .collect_pixels(
                |size: exr::math::Vec2<usize>, _| Blocks {
                    width: size.width(),
                    blocks: Vec::new(),
                },
                |blocks: &mut Blocks, pos: exr::math::Vec2<usize>, (v,): (f32,)| {
                    blocks.set(pos.x(), pos.y(), v)
                },
            )
            .first_valid_layer()
            .all_attributes()
            .non_parallel()
            .from_buffered(&mut *reader)
    };
    let image = unpanicked(read)?.map_err(from_exr)?;
    let layer = image.layer_data;
    let (w, h) = (layer.size.width(), layer.size.height());
    let data = layer
        .channel_data
        .pixels
        .into_samples(w * h)
        .ok_or_else(|| FormatError::Truncated {
            format: Format::Exr,
            detail: format!("the file holds pixels for only part of its {w}x{h} image"),
        })?;
    DepthMap::new(w, h, data)
}

pub(crate) fn encode<W: Write + Seek>(
    writer: &mut W,
    image: &DepthMap,
    channel: &str,
) -> Result<(), FormatError> {
    let mut list = SmallVec::new();
    list.push(AnyChannel::new(channel, FlatSamples::F32(image.data.clone())));
    let layer = Layer::new(
        (image.width, image.height),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(list),
    );
    Image::from_layer(layer)
        .write()
        .non_parallel()
        .to_buffered(writer)
        .map_err(from_exr)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    fn two_channel(names: [&str; 2]) -> Vec<u8> {
        let mut list = SmallVec::new();
        for (i, n) in names.iter().enumerate() {
            list.push(AnyChannel::new(*n, FlatSamples::F32(vec![i as f32 + 1.0; 6])));
        }
        let layer = Layer::new(
            (3, 2),
            LayerAttributes::default(),
            Encoding::UNCOMPRESSED,
            AnyChannels::sort(list),
        );
        let mut out = Cursor::new(Vec::new());
        Image::from_layer(layer).write().to_buffered(&mut out).unwrap();
        out.into_inner()
    }

    #[test]
    fn a_chunk_too_short_for_its_pixels_is_refused_before_it_is_inflated() {
        // A valid ZIP file of 3x2, then its data window widened to 2,000,000 columns: the
        // image is within the limits, but its one chunk of a few dozen bytes cannot inflate
        // to the 16 MB that the two rows now claim (exr would allocate them first).
        let image = DepthMap::new(3, 2, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).unwrap();
        let mut bytes = Cursor::new(Vec::new());
        encode(&mut bytes, &image, "Z").unwrap();
        let mut bytes = bytes.into_inner();
        assert_eq!(
            decode(&mut Cursor::new(&bytes), &Limits::default()).unwrap().data,
            image.data
        );

        let tag = b"dataWindow\0box2i\0\x10\0\0\0";
        let at = bytes.windows(tag.len()).position(|w| w == tag).unwrap() + tag.len();
        let x_max = at + 8; // after x_min and y_min
        assert_eq!(bytes[x_max..x_max + 4], 2i32.to_le_bytes());
        bytes[x_max..x_max + 4].copy_from_slice(&1_999_999i32.to_le_bytes());

        let e = decode(&mut Cursor::new(&bytes), &Limits::default()).unwrap_err();
        assert!(matches!(e, FormatError::Truncated { .. }), "{e:?}");
        let text = e.to_string();
        assert!(
            text.contains("bytes cannot hold the 16000000 bytes of its 2000000x2 pixels"),
            "{text}"
        );
    }

    #[test]
    fn channel_preference_is_z_then_r_then_y() {
        // Each channel holds its position in `names` + 1.
        for (names, want) in [
            (["R", "Z"], 2.0),
            (["G", "R"], 2.0),
            (["Y", "A"], 1.0),
            (["R", "Y"], 1.0),
        ] {
            let img = decode(&mut Cursor::new(two_channel(names)), &Limits::default()).unwrap();
            assert_eq!(img.data, vec![want; 6], "{names:?}");
        }
        // Renderers' multilayer files: the depth layer's Z, and never a normal's or a motion
        // vector's Z.
        for (names, want) in [
            (["ViewLayer.Combined.R", "ViewLayer.Depth.Z"], 2.0),
            (["ViewLayer.Normal.Z", "ViewLayer.Depth.Z"], 2.0),
            (["depth.Z", "R"], 1.0),
            (["Z", "ViewLayer.Depth.Z"], 1.0),
            (["ViewLayer.Vector.Z", "R"], 2.0),
        ] {
            let img = decode(&mut Cursor::new(two_channel(names)), &Limits::default()).unwrap();
            assert_eq!(img.data, vec![want; 6], "{names:?}");
        }
        let e = decode(&mut Cursor::new(two_channel(["G", "B"])), &Limits::default()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "unsupported EXR file: no flat layer has a Z, depth Z (such as ViewLayer.Depth.Z), R or Y \
             channel (channels: B, G)"
        );
        let e = decode(
            &mut Cursor::new(two_channel(["ViewLayer.Normal.Z", "ViewLayer.Normal.X"])),
            &Limits::default(),
        )
        .unwrap_err();
        assert!(
            e.to_string()
                .ends_with("(channels: ViewLayer.Normal.X, ViewLayer.Normal.Z)"),
            "{e}"
        );
    }
}
