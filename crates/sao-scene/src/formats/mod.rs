//! Depth-file formats (EXR, PFM, PNG16, NPY): bounded, checked decoders and encoders.
//!
//! Every decoder takes a [`Limits`] and refuses an image whose claimed size would need more
//! memory than it allows *before* allocating for it; pixel data is then read in chunks, so a
//! file that is shorter than its header claims costs no more memory than it holds. Truncated
//! or corrupt files are a typed [`FormatError`] that names the problem; nothing panics on bad
//! input. Errors do not repeat the file's path: callers add it (the CLI says "reading depth
//! map PATH: …").
//!
//! Encoders write to a temporary file in the target's directory and rename it over the
//! target only once everything is written, so a failure never leaves a partial or empty
//! output and an existing file is replaced only on success.
//!
//! The format is picked by extension ([`Format::from_path`]):
//!
//! | extension | reads | writes |
//! |---|---|---|
//! | `.exr` | f16/f32/u32 channel `Z`, else a depth layer's `Z` (`ViewLayer.Depth.Z`), else `R`, else `Y`, of the first layer that has one | one f32 channel (`Z` by default) |
//! | `.pfm` | `Pf` (greyscale), either endianness, rows bottom to top | `Pf`, little-endian |
//! | `.png` | 16-bit greyscale, raw values 0..=65535 | 8-bit or 16-bit greyscale of values in [0, 1] |
//! | `.npy` | 2-D `f2`, `f4`, `f8`, `u2` (axes of length 1 around them allowed), either byte order, C or Fortran order | 2-D `<f4` |
//!
//! Images are row-major with row 0 at the top, whatever order the file stores rows in.

mod exr_format;
mod npy;
mod pfm;
mod png_format;

use std::fmt;
use std::fs::File;
use std::io::{self, BufReader, BufWriter, Read, Write};
use std::path::Path;

use thiserror::Error;

/// Bytes read or reserved at a time while decoding pixel data.
pub(crate) const CHUNK_BYTES: usize = 1 << 20;

/// How much memory a decoder may commit to one image.
///
/// The budget is counted as the decoded f32 image, `width · height · 4` bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Largest decoded image in bytes; `None` for no limit. Default 512 MiB.
    pub max_bytes: Option<u64>,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_bytes: Some(512 << 20),
        }
    }
}

impl Limits {
    /// No limit beyond what the address space allows (for trusted files).
    pub fn no_limits() -> Limits {
        Limits { max_bytes: None }
    }

    /// Checks a claimed `width × height` image against the limit, before anything is
    /// allocated for it. Zero-sized images are refused too.
    pub fn check(&self, width: u64, height: u64) -> Result<(), FormatError> {
        if width == 0 || height == 0 {
            return Err(FormatError::ZeroSize { width, height });
        }
        let bytes = width
            .checked_mul(height)
            .and_then(|n| n.checked_mul(4))
            .filter(|&b| b <= isize::MAX as u64)
            .ok_or(FormatError::TooLarge {
                width,
                height,
                limit: self.max_bytes,
            })?;
        match self.max_bytes {
            Some(limit) if bytes > limit => Err(FormatError::TooLarge {
                width,
                height,
                limit: Some(limit),
            }),
            _ => Ok(()),
        }
    }
}

/// A decoded single-channel image: row-major, row 0 at the top, one f32 per pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthMap {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width · height` values, as stored in the file (no scaling).
    pub data: Vec<f32>,
}

impl DepthMap {
    /// An image of the given size and values; `data.len()` must be `width · height`.
    pub fn new(width: usize, height: usize, data: Vec<f32>) -> Result<DepthMap, FormatError> {
        if width == 0 || height == 0 {
            return Err(FormatError::ZeroSize {
                width: width as u64,
                height: height as u64,
            });
        }
        if width.checked_mul(height) != Some(data.len()) {
            return Err(FormatError::LengthMismatch {
                width,
                height,
                len: data.len(),
            });
        }
        Ok(DepthMap { width, height, data })
    }
}

/// A depth-file format, chosen by extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    /// OpenEXR.
    Exr,
    /// Portable float map.
    Pfm,
    /// PNG (16-bit greyscale in; 8- or 16-bit greyscale out).
    Png,
    /// NumPy `.npy`.
    Npy,
}

impl Format {
    /// All formats.
    pub const ALL: [Format; 4] = [Format::Exr, Format::Pfm, Format::Png, Format::Npy];

    /// The format of a path's extension (case-insensitive).
    pub fn from_path(path: &Path) -> Result<Format, FormatError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .unwrap_or_default();
        Format::from_extension(&ext).ok_or(FormatError::UnknownExtension(ext))
    }

    /// The format of an extension without the dot (case-insensitive), if known.
    pub fn from_extension(ext: &str) -> Option<Format> {
        match ext.to_ascii_lowercase().as_str() {
            "exr" => Some(Format::Exr),
            "pfm" => Some(Format::Pfm),
            "png" => Some(Format::Png),
            "npy" => Some(Format::Npy),
            _ => None,
        }
    }

    /// The extension without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Exr => "exr",
            Format::Pfm => "pfm",
            Format::Png => "png",
            Format::Npy => "npy",
        }
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Format::Exr => "EXR",
            Format::Pfm => "PFM",
            Format::Png => "PNG",
            Format::Npy => "NPY",
        })
    }
}

/// Bits per sample of a PNG output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PngDepth {
    /// 8-bit: `round(255·v)`, what an R8Unorm target holds.
    #[default]
    Eight,
    /// 16-bit: `round(65535·v)`.
    Sixteen,
}

/// How [`write()`] encodes an image.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WriteOptions {
    /// PNG sample depth; PNG stores values in [0, 1] (clamped; NaN as 0).
    pub png_depth: PngDepth,
    /// Name of the EXR channel. Default `Z`.
    pub exr_channel: String,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions {
            png_depth: PngDepth::Eight,
            exr_channel: "Z".to_string(),
        }
    }
}

/// Why a depth file could not be read or written.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum FormatError {
    /// The path has no extension or one that names no supported format.
    #[error("unknown extension {0:?}: want .exr, .pfm, .png or .npy")]
    UnknownExtension(String),
    /// The operating system refused to open, read or write.
    #[error(transparent)]
    Io(#[from] io::Error),
    /// The file ends before the data its header announces.
    #[error("truncated {format} file: {detail}")]
    Truncated {
        /// The format being decoded.
        format: Format,
        /// What was missing.
        detail: String,
    },
    /// The file is not a valid file of its format.
    #[error("invalid {format} file: {detail}")]
    Invalid {
        /// The format being decoded.
        format: Format,
        /// What is wrong.
        detail: String,
    },
    /// A valid file of a kind this module does not handle (e.g. a colour PFM).
    #[error("unsupported {format} file: {detail}")]
    Unsupported {
        /// The format being decoded.
        format: Format,
        /// What is not supported.
        detail: String,
    },
    /// The header claims an image larger than the [`Limits`] allow.
    #[error("image of {width}x{height} pixels exceeds the memory limit{}", match limit {
        Some(l) => format!(" of {} MiB", l >> 20),
        None => String::new(),
    })]
    TooLarge {
        /// Claimed width.
        width: u64,
        /// Claimed height.
        height: u64,
        /// The limit in bytes, if any.
        limit: Option<u64>,
    },
    /// The header claims a zero-sized image.
    #[error("image has zero size ({width}x{height})")]
    ZeroSize {
        /// Claimed width.
        width: u64,
        /// Claimed height.
        height: u64,
    },
    /// Samples and size disagree.
    #[error("image is {width}x{height} but holds {len} values")]
    LengthMismatch {
        /// Width.
        width: usize,
        /// Height.
        height: usize,
        /// Number of values.
        len: usize,
    },
}

/// Reads the depth map at `path`, by extension, within `limits`.
pub fn read(path: &Path, limits: &Limits) -> Result<DepthMap, FormatError> {
    let format = Format::from_path(path)?;
    let file = File::open(path)?;
    let mut reader = BufReader::new(file);
    decode(format, &mut reader, limits)
}

/// Decodes a depth map of `format` from `reader`, within `limits`.
pub fn decode<R: io::BufRead + io::Seek>(
    format: Format,
    reader: &mut R,
    limits: &Limits,
) -> Result<DepthMap, FormatError> {
    match format {
        Format::Pfm => pfm::decode(reader, limits),
        Format::Npy => npy::decode(reader, limits),
        Format::Png => png_format::decode(reader, limits),
        Format::Exr => exr_format::decode(reader, limits),
    }
}

/// Writes `image` to `path`, by extension, atomically (temporary file, then rename).
pub fn write(path: &Path, image: &DepthMap, options: &WriteOptions) -> Result<(), FormatError> {
    let format = Format::from_path(path)?;
    write_atomic(path, |w| encode(format, w, image, options))
}

/// Encodes `image` as `format` into `writer`.
pub fn encode<W: Write + io::Seek>(
    format: Format,
    writer: &mut W,
    image: &DepthMap,
    options: &WriteOptions,
) -> Result<(), FormatError> {
    if image.width.checked_mul(image.height) != Some(image.data.len()) {
        return Err(FormatError::LengthMismatch {
            width: image.width,
            height: image.height,
            len: image.data.len(),
        });
    }
    match format {
        Format::Pfm => pfm::encode(writer, image),
        Format::Npy => npy::encode(writer, image),
        Format::Png => png_format::encode(writer, image, options.png_depth),
        Format::Exr => exr_format::encode(writer, image, &options.exr_channel),
    }
}

/// Writes an 8-bit RGB PNG (`3·width·height` bytes, row-major) atomically: pictures such as
/// a shaded view or a heat map.
pub fn write_rgb8_png(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<(), FormatError> {
    write_atomic(path, |w| png_format::encode_rgb8(w, width, height, rgb))
}

/// A greyscale mask, row-major: `true` where the mask is non-zero.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mask {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width · height` flags.
    pub keep: Vec<bool>,
}

/// Reads an 8- or 16-bit PNG mask (the first channel of grey or colour; non-zero keeps).
pub fn read_mask(path: &Path, limits: &Limits) -> Result<Mask, FormatError> {
    let file = File::open(path)?;
    png_format::decode_mask(&mut BufReader::new(file), limits)
}

/// Writes through `fill` to a temporary file beside `path`, syncs it and renames it over
/// `path`. On any error the temporary file is removed and `path` is left as it was.
pub fn write_atomic<F>(path: &Path, fill: F) -> Result<(), FormatError>
where
    F: FnOnce(&mut BufWriter<&File>) -> Result<(), FormatError>,
{
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let name = path.file_name().map(|n| n.to_string_lossy()).unwrap_or_default();
    let prefix = format!(".{name}.");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp");
    // A temporary file is private (0600); the output should get the mode any new file gets
    // (0666 less the umask), so create it that way.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let tmp = builder.tempfile_in(dir).map_err(|e| {
        // tempfile's message names its own scratch file; say what the caller can act on.
        if !dir.is_dir() {
            std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!("no directory {}", dir.display()),
            )
        } else {
            std::io::Error::new(
                e.kind(),
                format!("cannot create a file in {}: {}", dir.display(), e.kind()),
            )
        }
    })?;
    {
        let mut w = BufWriter::new(tmp.as_file());
        fill(&mut w)?;
        w.flush()?;
    }
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| FormatError::Io(e.error))?;
    Ok(())
}

/// Reads exactly `n` bytes in chunks, growing the buffer only as data arrives; a short
/// read is [`FormatError::Truncated`].
pub(crate) fn read_chunked<R: Read>(
    reader: &mut R,
    n: usize,
    format: Format,
    what: &str,
) -> Result<Vec<u8>, FormatError> {
    let mut out = Vec::with_capacity(n.min(CHUNK_BYTES));
    let mut chunk = vec![0u8; n.clamp(1, CHUNK_BYTES)];
    while out.len() < n {
        let want = (n - out.len()).min(chunk.len());
        let got = read_up_to(reader, &mut chunk[..want])?;
        if got == 0 {
            return Err(FormatError::Truncated {
                format,
                detail: format!("{what}: expected {n} bytes, found {}", out.len()),
            });
        }
        if out.capacity() - out.len() < got {
            // Grow geometrically but never past what the header announced.
            out.reserve_exact((n - out.len()).min(out.len().max(CHUNK_BYTES)));
        }
        out.extend_from_slice(&chunk[..got]);
    }
    Ok(out)
}

/// Reads until `buf` is full or the reader is at its end; returns the bytes read.
fn read_up_to<R: Read>(reader: &mut R, buf: &mut [u8]) -> io::Result<usize> {
    let mut filled = 0;
    while filled < buf.len() {
        match reader.read(&mut buf[filled..]) {
            Ok(0) => break,
            Ok(k) => filled += k,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(filled)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    fn sample(width: usize, height: usize) -> DepthMap {
        let data = (0..width * height)
            .map(|i| (i as f32 * 0.37).sin() * 0.5 + 0.5)
            .collect();
        DepthMap::new(width, height, data).unwrap()
    }

    #[test]
    fn extensions_pick_formats() {
        for f in Format::ALL {
            let p = format!("a/b.{}", f.extension().to_uppercase());
            assert_eq!(Format::from_path(Path::new(&p)).unwrap(), f);
        }
        let e = Format::from_path(Path::new("x.tiff")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown extension \"tiff\": want .exr, .pfm, .png or .npy"
        );
        assert!(Format::from_path(Path::new("noext")).is_err());
    }

    #[test]
    fn limits_refuse_absurd_sizes() {
        let l = Limits::default();
        l.check(1920, 1080).unwrap();
        let e = l.check(100_000, 100_000).unwrap_err();
        assert_eq!(
            e.to_string(),
            "image of 100000x100000 pixels exceeds the memory limit of 512 MiB"
        );
        assert!(Limits::no_limits().check(100_000, 100_000).is_ok());
        assert!(Limits::no_limits().check(u64::MAX, u64::MAX).is_err());
        assert!(matches!(l.check(0, 5), Err(FormatError::ZeroSize { .. })));
    }

    #[test]
    fn float_formats_round_trip_exactly() {
        for format in [Format::Pfm, Format::Npy, Format::Exr] {
            let img = sample(7, 5);
            let mut buf = Cursor::new(Vec::new());
            encode(format, &mut buf, &img, &WriteOptions::default()).unwrap();
            buf.set_position(0);
            let back = decode(format, &mut buf, &Limits::default()).unwrap();
            assert_eq!(back, img, "{format}");
        }
    }

    #[test]
    fn png_round_trips_to_its_precision() {
        let img = sample(9, 4);
        for (depth, scale) in [(PngDepth::Eight, 255.0f32), (PngDepth::Sixteen, 65535.0)] {
            let mut buf = Cursor::new(Vec::new());
            let options = WriteOptions {
                png_depth: depth,
                ..WriteOptions::default()
            };
            encode(Format::Png, &mut buf, &img, &options).unwrap();
            buf.set_position(0);
            if depth == PngDepth::Eight {
                // 8-bit is an output format only; as input it is refused.
                let e = decode(Format::Png, &mut buf, &Limits::default()).unwrap_err();
                assert!(e.to_string().contains("16-bit"), "{e}");
                buf.set_position(0);
                let m = png_format::decode_mask(&mut buf, &Limits::default()).unwrap();
                assert_eq!(m.keep.len(), 36);
                continue;
            }
            let back = decode(Format::Png, &mut buf, &Limits::default()).unwrap();
            assert_eq!((back.width, back.height), (9, 4));
            for (a, b) in back.data.iter().zip(&img.data) {
                assert_eq!(*a, (b * scale).round());
            }
        }
    }

    #[test]
    fn every_decoder_reports_truncation_and_garbage() {
        for format in Format::ALL {
            let img = sample(16, 8);
            let mut buf = Cursor::new(Vec::new());
            let options = WriteOptions {
                png_depth: PngDepth::Sixteen,
                ..WriteOptions::default()
            };
            encode(format, &mut buf, &img, &options).unwrap();
            let bytes = buf.into_inner();
            // (PNG needs nothing after its image data, so cut inside that.)
            for cut in [0, 1, 5, bytes.len() / 2, bytes.len() * 3 / 4] {
                let e = decode(format, &mut Cursor::new(&bytes[..cut]), &Limits::default());
                assert!(e.is_err(), "{format} cut at {cut} decoded");
            }
            let garbage: Vec<u8> = (0..300u32).map(|i| (i * 7 + 3) as u8).collect();
            assert!(decode(format, &mut Cursor::new(&garbage), &Limits::default()).is_err());
            let tight = Limits { max_bytes: Some(100) };
            let e = decode(format, &mut Cursor::new(&bytes), &tight).unwrap_err();
            assert!(matches!(e, FormatError::TooLarge { .. }), "{format}: {e}");
        }
    }

    #[test]
    fn mutated_files_never_panic() {
        // A cheap, deterministic stand-in for fuzzing: flip bytes all over valid files.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for format in Format::ALL {
            let mut buf = Cursor::new(Vec::new());
            let options = WriteOptions {
                png_depth: PngDepth::Sixteen,
                ..WriteOptions::default()
            };
            encode(format, &mut buf, &sample(12, 9), &options).unwrap();
            let good = buf.into_inner();
            for _ in 0..150 {
                let mut bad = good.clone();
                for _ in 0..1 + next() % 4 {
                    let at = (next() % bad.len() as u64) as usize;
                    bad[at] = next() as u8;
                }
                let limits = Limits {
                    max_bytes: Some(1 << 20),
                };
                // Ok or a typed error; the point is that it returns.
                let _ = decode(format, &mut Cursor::new(&bad), &limits);
            }
        }
    }

    #[test]
    fn atomic_writes_leave_nothing_on_failure() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.pfm");
        std::fs::write(&target, b"old").unwrap();
        let e = write_atomic(&target, |w| {
            w.write_all(b"partial")?;
            Err(FormatError::Io(io::Error::other("boom")))
        });
        assert!(e.is_err());
        assert_eq!(std::fs::read(&target).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        write(&target, &sample(3, 3), &WriteOptions::default()).unwrap();
        assert_eq!(read(&target, &Limits::default()).unwrap(), sample(3, 3));
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        // Into a directory that does not exist: that is what the error says, not the name of
        // a temporary file that was never made.
        let missing = dir.path().join("no/such/out.pfm");
        let e = write(&missing, &sample(2, 2), &WriteOptions::default()).unwrap_err();
        let want = format!("no directory {}", dir.path().join("no/such").display());
        assert!(matches!(&e, FormatError::Io(io) if io.to_string() == want), "{e}");
        assert!(!dir.path().join("no").exists());
    }

    #[cfg(unix)]
    #[test]
    fn outputs_get_the_mode_of_any_new_file_not_the_temporary_files() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        let target = dir.path().join("out.pfm");
        write(&target, &sample(2, 2), &WriteOptions::default()).unwrap();
        let probe = dir.path().join("probe");
        std::fs::write(&probe, b"").unwrap(); // 0666 less this process's umask
        assert_eq!(
            mode(&target),
            mode(&probe),
            "{:o} vs {:o}",
            mode(&target),
            mode(&probe)
        );
    }
}
