//! OpenEXR: one channel of the first layer that has `Z`, else `R`, else `Y` (f16, f32 or
//! u32 samples, read as f32); written as a single f32 channel, ZIP-compressed.

use std::io::{BufRead, Seek, SeekFrom, Write};

use exr::prelude::{
    AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer, LayerAttributes, ReadChannels, ReadLayers,
    ReadSpecificChannel, SmallVec, WritableImage,
};

use super::{DepthMap, Format, FormatError, Limits, CHUNK_BYTES};

/// Channels tried, in order of preference.
const CHANNELS: [&str; 3] = ["Z", "R", "Y"];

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

pub(crate) fn decode<R: BufRead + Seek>(reader: &mut R, limits: &Limits) -> Result<DepthMap, FormatError> {
    let start = reader.stream_position()?;
    // Header first: pick the channel and check the size before any pixel is decoded.
    let meta = exr::meta::MetaData::read_from_buffered(&mut *reader, false).map_err(from_exr)?;
    let (name, size) = meta
        .headers
        .iter()
        .filter(|h| !h.deep)
        .find_map(|h| {
            CHANNELS.iter().find_map(|want| {
                h.channels
                    .list
                    .iter()
                    .any(|c| c.name.eq(want))
                    .then_some((*want, h.layer_size))
            })
        })
        .ok_or_else(|| FormatError::Unsupported {
            format: Format::Exr,
            detail: "no flat layer has a Z, R or Y channel".into(),
        })?;
    limits.check(size.width() as u64, size.height() as u64)?;
    reader.seek(SeekFrom::Start(start))?;
    let read = || {
        exr::prelude::read()
            .no_deep_data()
            .largest_resolution_level()
            .specific_channels()
            .required(name)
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
    // The exr crate is fuzzed, but a decoder bug must still not take the process down.
    let image = std::panic::catch_unwind(std::panic::AssertUnwindSafe(read))
        .map_err(|_| FormatError::Invalid {
            format: Format::Exr,
            detail: "the EXR decoder failed on this file".into(),
        })?
        .map_err(from_exr)?;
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
        let e = decode(&mut Cursor::new(two_channel(["G", "B"])), &Limits::default()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "unsupported EXR file: no flat layer has a Z, R or Y channel"
        );
    }
}
