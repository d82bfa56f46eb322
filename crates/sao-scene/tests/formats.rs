//! The depth decoders against files written here by other means (the `exr` and `png`
//! crates, hand-built `.npy` bytes): each claim of `formats`' docs is read back value by
//! value, and bad files give the typed error whose message names the problem.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::io::Cursor;

use exr::prelude::{
    f16, AnyChannel, AnyChannels, Blocks, Compression, Encoding, FlatSamples, Image, ImageAttributes,
    IntegerBounds, Layer, LayerAttributes, LineOrder, SmallVec, WritableImage,
};
use sao_scene::formats::{self, DepthMap, Format, FormatError, Limits};

/// Counts the largest single allocation of each thread, so that a test can show that a
/// decoder allocated no more than its input holds (`largest_allocation`).
struct Largest;

thread_local! {
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

fn note(size: usize) {
    // `try_with`: nothing to note once the thread's locals are gone.
    let _ = LARGEST.try_with(|l| l.set(l.get().max(size)));
}

// SAFETY: forwards to the system allocator, only noting sizes.
unsafe impl GlobalAlloc for Largest {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        // SAFETY: same contract as ours.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        // SAFETY: same contract as ours.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as ours.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note(new_size);
        // SAFETY: same contract as ours.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Largest = Largest;

/// Runs `f`; returns its result and the largest allocation this thread made meanwhile.
fn largest_allocation<T>(f: impl FnOnce() -> T) -> (T, usize) {
    LARGEST.with(|l| l.set(0));
    let out = f();
    (out, LARGEST.with(Cell::get))
}

fn decode(format: Format, bytes: &[u8]) -> Result<DepthMap, FormatError> {
    formats::decode(format, &mut Cursor::new(bytes), &Limits::default())
}

/// Asserts that `result` is the error `kind` names and that its message contains `want`.
#[track_caller]
fn assert_error(result: Result<DepthMap, FormatError>, kind: &str, want: &str) {
    let e = match result {
        Ok(img) => panic!("decoded a {}x{} image, expected {kind}", img.width, img.height),
        Err(e) => e,
    };
    let got = match &e {
        FormatError::Truncated { .. } => "Truncated",
        FormatError::Invalid { .. } => "Invalid",
        FormatError::Unsupported { .. } => "Unsupported",
        FormatError::TooLarge { .. } => "TooLarge",
        FormatError::ZeroSize { .. } => "ZeroSize",
        FormatError::Io(_) => "Io",
        _ => "other",
    };
    let text = e.to_string();
    assert_eq!(got, kind, "{text}");
    assert!(text.contains(want), "{text:?} lacks {want:?}");
}

// ---------------------------------------------------------------------------------------
// EXR

fn exr_layer(
    name: Option<&str>,
    (w, h): (usize, usize),
    channels: Vec<(&str, FlatSamples)>,
    encoding: Encoding,
) -> Layer<AnyChannels<FlatSamples>> {
    let mut list = SmallVec::new();
    for (n, samples) in channels {
        list.push(AnyChannel::new(n, samples));
    }
    let attributes = match name {
        Some(n) => LayerAttributes::named(n),
        None => LayerAttributes::default(),
    };
    Layer::new((w, h), attributes, encoding, AnyChannels::sort(list))
}

fn exr_bytes(layers: Vec<Layer<AnyChannels<FlatSamples>>>) -> Vec<u8> {
    let (w, h) = layers
        .iter()
        .fold((0, 0), |(w, h), l| (w.max(l.size.x()), h.max(l.size.y())));
    let attributes = ImageAttributes::new(IntegerBounds::from_dimensions((w, h)));
    let mut out = Cursor::new(Vec::new());
    Image::from_layers(attributes, layers)
        .write()
        .non_parallel()
        .to_buffered(&mut out)
        .unwrap();
    out.into_inner()
}

fn one_channel_exr(size: (usize, usize), name: &str, samples: FlatSamples, encoding: Encoding) -> Vec<u8> {
    exr_bytes(vec![exr_layer(None, size, vec![(name, samples)], encoding)])
}

/// f16 values that are exact in f16: zero, signs, the smallest subnormal and normal, the
/// largest finite value, fractions and infinity.
fn f16_values() -> Vec<f32> {
    let mut v = vec![
        0.0,
        -0.0,
        1.0,
        0.5,
        0.25,
        -3.75,
        1.5,
        2048.0,
        65504.0,
        6.103_515_6e-5, // 2^-14
        5.960_464_5e-8, // 2^-24
        f32::INFINITY,
    ];
    v.extend((0..12).map(|i| i as f32 * 0.125));
    v
}

#[test]
fn exr_f16_channels_read_exactly() {
    let want = f16_values();
    let half: Vec<f16> = want.iter().map(|&v| f16::from_f32(v)).collect();
    for (h, v) in half.iter().zip(&want) {
        assert_eq!(h.to_f32().to_bits(), v.to_bits(), "{v} is not exact in f16");
    }
    // 6×4; lossless codecs that handle f16 (PXR24 is lossless for f16 only).
    for compression in [
        Compression::Uncompressed,
        Compression::RLE,
        Compression::ZIP1,
        Compression::ZIP16,
        Compression::PIZ,
        Compression::PXR24,
    ] {
        let encoding = Encoding {
            compression,
            ..Encoding::UNCOMPRESSED
        };
        let bytes = one_channel_exr((6, 4), "Z", FlatSamples::F16(half.clone()), encoding);
        let img = decode(Format::Exr, &bytes).unwrap_or_else(|e| panic!("{compression:?}: {e}"));
        assert_eq!((img.width, img.height), (6, 4));
        let bits = |d: &[f32]| d.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&img.data), bits(&want), "{compression:?}");
    }
}

#[test]
fn exr_u32_channels_read_as_their_f32_values() {
    // All exact in f32: below 2^24, or multiples of a power of two that fit 24 bits.
    let want: Vec<u32> = vec![
        0,
        1,
        2,
        255,
        256,
        65535,
        65536,
        1 << 24,
        4_000_000_000,
        12345,
        7,
        99,
    ];
    for (channel, compression) in [("Z", Compression::Uncompressed), ("R", Compression::ZIP16)] {
        let encoding = Encoding {
            compression,
            ..Encoding::UNCOMPRESSED
        };
        let bytes = one_channel_exr((4, 3), channel, FlatSamples::U32(want.clone()), encoding);
        let img = decode(Format::Exr, &bytes).unwrap();
        assert_eq!((img.width, img.height), (4, 3));
        let exact: Vec<f32> = want.iter().map(|&v| v as f32).collect();
        assert_eq!(img.data, exact, "{channel} {compression:?}");
        assert_eq!(img.data[8], 4.0e9);
    }
}

#[test]
fn exr_picks_z_over_r_over_y_whatever_their_sample_types() {
    // Z as u32 beside R as f16 and Y as f32: Z wins, and it is read as a number.
    let size = (3, 2);
    let z: Vec<u32> = (10..16).collect();
    let r: Vec<f16> = (0..6).map(|i| f16::from_f32(i as f32 * 0.5)).collect();
    let y = vec![9.0f32; 6];
    let layer = exr_layer(
        None,
        size,
        vec![
            ("Y", FlatSamples::F32(y.clone())),
            ("R", FlatSamples::F16(r.clone())),
            ("Z", FlatSamples::U32(z.clone())),
        ],
        Encoding::UNCOMPRESSED,
    );
    let img = decode(Format::Exr, &exr_bytes(vec![layer])).unwrap();
    assert_eq!(img.data, z.iter().map(|&v| v as f32).collect::<Vec<_>>());

    let layer = exr_layer(
        None,
        size,
        vec![("Y", FlatSamples::F32(y)), ("R", FlatSamples::F16(r))],
        Encoding::UNCOMPRESSED,
    );
    let img = decode(Format::Exr, &exr_bytes(vec![layer])).unwrap();
    assert_eq!(img.data, [0.0, 0.5, 1.0, 1.5, 2.0, 2.5]);
}

#[test]
fn exr_reads_the_first_layer_that_has_a_depth_channel() {
    // Layer "colour" has no Z/R/Y; layer "depth" (a different size) has Z in f16.
    let colour = exr_layer(
        Some("colour"),
        (5, 5),
        vec![("G", FlatSamples::F32(vec![7.0; 25]))],
        Encoding::UNCOMPRESSED,
    );
    let depth_values: Vec<f32> = (0..8).map(|i| i as f32 * 0.25).collect();
    let depth = exr_layer(
        Some("depth"),
        (4, 2),
        vec![(
            "Z",
            FlatSamples::F16(depth_values.iter().map(|&v| f16::from_f32(v)).collect()),
        )],
        Encoding::SMALL_LOSSLESS,
    );
    let later = exr_layer(
        Some("later"),
        (4, 2),
        vec![("Z", FlatSamples::F32(vec![-1.0; 8]))],
        Encoding::UNCOMPRESSED,
    );
    let img = decode(Format::Exr, &exr_bytes(vec![colour, depth, later])).unwrap();
    assert_eq!((img.width, img.height), (4, 2));
    assert_eq!(img.data, depth_values);
}

#[test]
fn exr_tiles_and_decreasing_line_order_keep_row_zero_at_the_top() {
    let (w, h) = (9, 7);
    let values: Vec<f32> = (0..w * h).map(|i| i as f32).collect();
    let tiled = Encoding {
        compression: Compression::ZIP16,
        blocks: Blocks::Tiles(exr::math::Vec2(4, 4)),
        line_order: LineOrder::Increasing,
    };
    let decreasing = Encoding {
        line_order: LineOrder::Decreasing,
        ..Encoding::UNCOMPRESSED
    };
    for encoding in [tiled, decreasing] {
        let bytes = one_channel_exr((w, h), "Z", FlatSamples::F32(values.clone()), encoding);
        let img = decode(Format::Exr, &bytes).unwrap();
        assert_eq!((img.width, img.height), (w, h));
        assert_eq!(img.data, values, "{encoding:?}");
    }
}

/// An uncompressed 16×32 f32 `Z` image: one 72-byte chunk per row (y, size, 16 floats),
/// after the header and a 32-entry offset table. Returns the file and where its offset
/// table (the header's end) and its pixel data start.
fn uncompressed_exr() -> (Vec<u8>, usize, usize) {
    let (w, h) = (16, 32);
    let values: Vec<f32> = (0..w * h).map(|i| i as f32 / 7.0).collect();
    let bytes = one_channel_exr((w, h), "Z", FlatSamples::F32(values), Encoding::UNCOMPRESSED);
    let pixels = h * (8 + 4 * w);
    let table = bytes.len() - pixels - 8 * h;
    let first_chunk = u64::from_le_bytes(bytes[table..table + 8].try_into().unwrap());
    assert_eq!(first_chunk as usize, table + 8 * h, "layout is not as assumed");
    (bytes, table, table + 8 * h)
}

#[test]
fn truncated_exr_files_are_truncated_errors() {
    let (bytes, table, pixels) = uncompressed_exr();
    assert!(decode(Format::Exr, &bytes).is_ok());
    let cuts = [
        0,
        3,                                   // inside the magic number
        6,                                   // inside the version
        20,                                  // inside the first attribute
        table / 2,                           // mid header
        table - 1,                           // before the header's end byte
        table + 12,                          // inside the offset table
        pixels + 4,                          // inside the first chunk's header
        pixels + 40,                         // inside the first row's samples
        pixels + (bytes.len() - pixels) / 2, // mid pixel data
        bytes.len() - 1,                     // the last byte missing
    ];
    for cut in cuts {
        let result = decode(Format::Exr, &bytes[..cut]);
        let text = format!("{result:?}");
        assert!(
            matches!(
                result,
                Err(FormatError::Truncated {
                    format: Format::Exr,
                    ..
                })
            ),
            "cut at {cut} of {}: {text}",
            bytes.len()
        );
        let e = result.unwrap_err().to_string();
        assert!(
            e.starts_with("truncated EXR file: the file ends early"),
            "cut at {cut}: {e}"
        );
    }
}

#[test]
fn garbage_and_wrong_magic_exr_files_are_invalid_errors() {
    let (bytes, _, _) = uncompressed_exr();
    // The magic is 76 2f 31 01; change its first byte.
    let mut wrong_magic = bytes.clone();
    wrong_magic[0] = b'v' + 1;
    assert_error(
        decode(Format::Exr, &wrong_magic),
        "Invalid",
        "invalid EXR file: file identifier missing",
    );
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let noise: Vec<u8> = (0..4096)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state as u8
        })
        .collect();
    assert_error(
        decode(Format::Exr, &noise),
        "Invalid",
        "invalid EXR file: file identifier missing",
    );
    // A right magic and version followed by noise: still a typed error, no panic.
    let mut magic_then_noise = bytes[..8].to_vec();
    magic_then_noise.extend_from_slice(&noise);
    let e = decode(Format::Exr, &magic_then_noise).unwrap_err();
    assert!(
        matches!(e, FormatError::Invalid { .. } | FormatError::Truncated { .. }),
        "{e}"
    );
    assert!(e.to_string().contains(" EXR file: "), "{e}");
}

// ---------------------------------------------------------------------------------------
// NPY

/// A `.npy` file of format `version` with the header dict `dict` (padded with spaces and
/// ended by a newline to a multiple of 64 bytes, as numpy does) and `body`.
fn npy(version: u8, dict: &str, body: &[u8]) -> Vec<u8> {
    let len_bytes = if version == 1 { 2 } else { 4 };
    let unpadded = 8 + len_bytes + dict.len() + 1;
    let mut header = dict.to_string();
    header.push_str(&" ".repeat(unpadded.next_multiple_of(64) - unpadded));
    header.push('\n');
    let mut v = b"\x93NUMPY".to_vec();
    v.extend_from_slice(&[version, 0]);
    if version == 1 {
        v.extend_from_slice(&(header.len() as u16).to_le_bytes());
    } else {
        v.extend_from_slice(&(header.len() as u32).to_le_bytes());
    }
    assert_eq!((v.len() + header.len()) % 64, 0);
    v.extend_from_slice(header.as_bytes());
    v.extend_from_slice(body);
    v
}

fn c_dict(descr: &str, shape: &str) -> String {
    format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}")
}

const SIX: [f32; 6] = [0.5, -1.25, 3.0, 1e-3, 1e30, -0.0];

fn le_f4(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

#[test]
fn npy_versions_one_two_and_three_read_the_same_values() {
    let dict = c_dict("<f4", "(2, 3)");
    for version in [1, 2, 3] {
        let img = decode(Format::Npy, &npy(version, &dict, &le_f4(&SIX))).unwrap();
        assert_eq!((img.width, img.height), (3, 2), "v{version}");
        assert_eq!(
            img.data.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            SIX.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            "v{version}"
        );
    }
    // Version 2's header length is four bytes: a header over 65535 bytes is for version 2
    // only, and this one is refused for its length (the limit is 64 KiB), not misread.
    let long = format!("{}{}", c_dict("<f4", "(2, 3)"), " ".repeat(70_000));
    let bytes = npy(2, &long, &le_f4(&SIX));
    let header_len = u32::from_le_bytes(bytes[8..12].try_into().unwrap());
    assert!(header_len > 70_000);
    assert_error(
        decode(Format::Npy, &bytes),
        "Invalid",
        &format!("header of {header_len} bytes is longer than 65536"),
    );
    // Version 3's header is UTF-8, and a non-ASCII key sits beside the ones read.
    let dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), 'note': 'Tiefe €', }";
    let img = decode(Format::Npy, &npy(3, dict, &le_f4(&SIX))).unwrap();
    assert_eq!(img.data[..3], SIX[..3]);
    let e = decode(Format::Npy, &npy(4, &c_dict("<f4", "(2, 3)"), &le_f4(&SIX)));
    assert_error(e, "Unsupported", "unsupported NPY file: format version 4.0");
}

#[test]
fn npy_non_ascii_dtypes_are_errors_not_panics() {
    // A UTF-8 (version 3) header whose descr starts with a multi-byte character.
    for descr in ["é4", "€f4", "<é"] {
        let dict = c_dict(descr, "(2, 3)");
        let result = std::panic::catch_unwind(|| decode(Format::Npy, &npy(3, &dict, &le_f4(&SIX))));
        let result = result.unwrap_or_else(|_| panic!("descr {descr:?} panicked"));
        let kind = if descr.starts_with('<') {
            "Unsupported"
        } else {
            "Invalid"
        };
        assert_error(result, kind, &format!("dtype {descr:?}"));
    }
    // Latin-1 bytes are not UTF-8: refused as such.
    let mut bytes = npy(1, &c_dict("<f4", "(2, 3)"), &le_f4(&SIX));
    bytes[12] = 0xe9;
    assert_error(decode(Format::Npy, &bytes), "Invalid", "header is not text");
}

#[test]
fn npy_dtypes_in_both_byte_orders() {
    let f4 = [1.5f32, -2.0, 1e-7, 3.25, 1e20, 0.0];
    let f8 = [0.1f64, -2.5, 1e-300, 1e300, 7.0, 0.0];
    let u2 = [0u16, 1, 258, 32768, 65535, 1000];
    // IEEE binary16 bits of 1.5, −2, 2⁻²⁴ (the smallest subnormal), 65504 (the largest),
    // +∞ and −0.
    let f2 = [0x3e00u16, 0xc000, 0x0001, 0x7bff, 0x7c00, 0x8000];
    let f2_values = [1.5f32, -2.0, 5.960_464_5e-8, 65504.0, f32::INFINITY, -0.0];
    let cases: Vec<(&str, Vec<u8>, Vec<f32>)> = vec![
        (
            "<f2",
            f2.iter().flat_map(|v| v.to_le_bytes()).collect(),
            f2_values.to_vec(),
        ),
        (
            ">f2",
            f2.iter().flat_map(|v| v.to_be_bytes()).collect(),
            f2_values.to_vec(),
        ),
        (
            "<f4",
            f4.iter().flat_map(|v| v.to_le_bytes()).collect(),
            f4.to_vec(),
        ),
        (
            ">f4",
            f4.iter().flat_map(|v| v.to_be_bytes()).collect(),
            f4.to_vec(),
        ),
        (
            "<f8",
            f8.iter().flat_map(|v| v.to_le_bytes()).collect(),
            f8.iter().map(|&v| v as f32).collect(),
        ),
        (
            ">f8",
            f8.iter().flat_map(|v| v.to_be_bytes()).collect(),
            f8.iter().map(|&v| v as f32).collect(),
        ),
        (
            "<u2",
            u2.iter().flat_map(|v| v.to_le_bytes()).collect(),
            u2.iter().map(|&v| v as f32).collect(),
        ),
        (
            ">u2",
            u2.iter().flat_map(|v| v.to_be_bytes()).collect(),
            u2.iter().map(|&v| v as f32).collect(),
        ),
    ];
    for (descr, body, want) in cases {
        // ML depth models' (1, H, W), (1, 1, H, W) and (H, W, 1) hold the same image.
        for shape in ["(2, 3)", "(2, 3, 1)", "(1, 2, 3)", "(1, 1, 2, 3)", "(1, 2, 3, 1)"] {
            let img = decode(Format::Npy, &npy(1, &c_dict(descr, shape), &body)).unwrap();
            assert_eq!((img.width, img.height), (3, 2), "{descr} {shape}");
            let same = img
                .data
                .iter()
                .zip(&want)
                .all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "{descr} {shape}: {:?}, want {want:?}", img.data);
        }
    }
    // A row or a column stays one: (1, 6) is 6 wide, (6, 1) 6 high.
    let img = decode(Format::Npy, &npy(1, &c_dict("<f4", "(1, 6)"), &le_f4(&SIX))).unwrap();
    assert_eq!((img.width, img.height), (6, 1));
    let img = decode(Format::Npy, &npy(1, &c_dict("<f4", "(6, 1)"), &le_f4(&SIX))).unwrap();
    assert_eq!((img.width, img.height), (1, 6));
    for shape in ["(1, 2, 3, 3)", "(2, 1, 3)", "(6,)"] {
        assert_error(
            decode(Format::Npy, &npy(1, &c_dict("<f4", shape), &le_f4(&SIX))),
            "Unsupported",
            "want (height, width), with axes of length 1 around them at most",
        );
    }
    // f8 beyond f32's range saturates to infinity, as `as f32` does.
    assert_eq!(1e300f64 as f32, f32::INFINITY);
    assert_error(
        decode(Format::Npy, &npy(1, &c_dict("<i4", "(2, 3)"), &[0; 24])),
        "Unsupported",
        "dtype \"<i4\"; want f2, f4, f8 or u2",
    );
    assert_error(
        decode(Format::Npy, &npy(1, &c_dict("f4", "(2, 3)"), &[0; 24])),
        "Invalid",
        "dtype \"f4\" has no byte order",
    );
}

#[test]
fn npy_fortran_order_is_column_major_for_both_aspect_ratios() {
    for (h, w) in [(2usize, 3usize), (3, 2), (1, 4), (4, 1)] {
        // The image value at (y, x) is 10·y + x; Fortran order stores x-major columns.
        let mut body = Vec::new();
        for x in 0..w {
            for y in 0..h {
                body.extend_from_slice(&((10 * y + x) as f32).to_le_bytes());
            }
        }
        let dict = format!("{{'descr': '<f4', 'fortran_order': True, 'shape': ({h}, {w}), }}");
        let img = decode(Format::Npy, &npy(1, &dict, &body)).unwrap();
        assert_eq!((img.width, img.height), (w, h));
        let want: Vec<f32> = (0..h * w).map(|i| (10 * (i / w) + i % w) as f32).collect();
        assert_eq!(img.data, want, "{h}x{w}");
    }
}

#[test]
fn truncated_and_garbage_npy_files_name_the_part_missing() {
    let bytes = npy(1, &c_dict("<f4", "(2, 3)"), &le_f4(&SIX));
    assert_error(
        decode(Format::Npy, &bytes[..5]),
        "Truncated",
        "truncated NPY file: magic and version: expected 8 bytes, found 5",
    );
    assert_error(
        decode(Format::Npy, &bytes[..9]),
        "Truncated",
        "header length: expected 2 bytes, found 1",
    );
    assert_error(
        decode(Format::Npy, &bytes[..40]),
        "Truncated",
        "header: expected 118 bytes, found 30",
    );
    assert_error(
        decode(Format::Npy, &bytes[..bytes.len() - 3]),
        "Truncated",
        "array data: expected 24 bytes, found 21",
    );
    let mut wrong = bytes.clone();
    wrong[1] = b'n';
    assert_error(decode(Format::Npy, &wrong), "Invalid", "magic is not \\x93NUMPY");
}

/// Issue 17, found by `fuzz/decode_exr`: a 1,280-byte file whose header claims about 100
/// million pixels (within the 512 MiB limit) made the decoder allocate all 402 MB before it
/// read a pixel. Pixel storage now grows with the pixels decoded.
#[test]
fn issue_17_exr_that_claims_more_pixels_than_it_holds_allocates_little() {
    let bytes = include_bytes!("data/fuzz/exr-claims-400mb.exr");
    let (result, largest) = largest_allocation(|| decode(Format::Exr, bytes));
    assert!(
        result.is_err(),
        "decoded {:?}",
        result.map(|m| (m.width, m.height))
    );
    assert!(largest < 16 << 20, "largest allocation {largest} bytes");
    // A valid file still reads whole, in either line order and across several blocks.
    let (w, h) = (1031, 300);
    let values: Vec<f32> = (0..w * h).map(|i| i as f32).collect();
    for encoding in [Encoding::UNCOMPRESSED, Encoding::SMALL_LOSSLESS] {
        let bytes = one_channel_exr((w, h), "Z", FlatSamples::F32(values.clone()), encoding);
        let img = decode(Format::Exr, &bytes).unwrap();
        assert_eq!((img.width, img.height), (w, h));
        assert!(img.data == values, "{encoding:?}");
    }
}

/// Issue 17, found by CI's `decode_exr` run: a 994-byte EXR of one ZIP scan line whose
/// data window claims 83,886,104 columns (335 MB of f32, within the 512 MiB limit) made exr
/// allocate the whole decoded block before it inflated a chunk of a few dozen bytes. A chunk
/// too short to decode to its block is now refused before exr sees it.
#[test]
fn issue_17_exr_chunk_that_cannot_inflate_to_its_block_allocates_little() {
    let bytes = include_bytes!("data/fuzz/exr-chunk-claims-335mb.exr");
    let (result, largest) = largest_allocation(|| decode(Format::Exr, bytes));
    assert_error(result, "Truncated", "bytes cannot hold the 335544416 bytes");
    assert!(largest < 16 << 20, "largest allocation {largest} bytes");
    // The bound on each method's expansion refuses no valid file: zeros, the data that
    // compresses most, still read back under every method exr writes, in f32 and f16.
    let (w, h) = (1031, 300);
    for compression in [
        Compression::Uncompressed,
        Compression::RLE,
        Compression::ZIP1,
        Compression::ZIP16,
        Compression::PIZ,
        Compression::PXR24,
        Compression::B44,
        Compression::B44A,
        Compression::DWAA(None),
        Compression::DWAB(None),
    ] {
        let encoding = Encoding {
            compression,
            ..Encoding::UNCOMPRESSED
        };
        for samples in [
            FlatSamples::F32(vec![0.0; w * h]),
            FlatSamples::F16(vec![f16::ZERO; w * h]),
        ] {
            let bytes = one_channel_exr((w, h), "Z", samples, encoding);
            let img = decode(Format::Exr, &bytes).unwrap_or_else(|e| panic!("{compression:?}: {e}"));
            assert!(img.data.iter().all(|&v| v == 0.0), "{compression:?}");
        }
    }
}

// ---------------------------------------------------------------------------------------
// PNG

fn png_bytes(w: u32, h: u32, color: png::ColorType, depth: png::BitDepth, data: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut out, w, h);
        encoder.set_color(color);
        encoder.set_depth(depth);
        if color == png::ColorType::Indexed {
            encoder.set_palette(vec![0, 0, 0, 255, 255, 255, 10, 20, 30, 200, 100, 50]);
        }
        let mut writer = encoder.write_header().unwrap();
        writer.write_image_data(data).unwrap();
    }
    out
}

#[test]
fn png16_grey_is_read_as_big_endian_raw_values() {
    // PNG stores samples big-endian; these differ from their byte swaps.
    let values: [u16; 6] = [0, 1, 0x0102, 5000, 0x8000, 65535];
    let data: Vec<u8> = values.iter().flat_map(|v| v.to_be_bytes()).collect();
    let bytes = png_bytes(3, 2, png::ColorType::Grayscale, png::BitDepth::Sixteen, &data);
    let img = decode(Format::Png, &bytes).unwrap();
    assert_eq!((img.width, img.height), (3, 2));
    assert_eq!(img.data, values.map(f32::from));
}

#[test]
fn colour_and_8_bit_pngs_are_refused_naming_their_colour_type() {
    use png::{BitDepth, ColorType};
    let (w, h) = (2, 2);
    // The reason names what is wrong: 8 bits, or 16 bits in more than one channel.
    let coarse = " (8 bits is too coarse for depth)";
    let channels = " (one channel: its value, not a colour or an alpha beside it)";
    let cases: [(ColorType, BitDepth, usize, &str, &str); 7] = [
        (ColorType::Rgb, BitDepth::Eight, 3, "Rgb8", coarse),
        (ColorType::Rgb, BitDepth::Sixteen, 6, "Rgb16", channels),
        (ColorType::Rgba, BitDepth::Eight, 4, "Rgba8", coarse),
        (ColorType::GrayscaleAlpha, BitDepth::Eight, 2, "La8", coarse),
        (ColorType::GrayscaleAlpha, BitDepth::Sixteen, 4, "La16", channels),
        (ColorType::Indexed, BitDepth::Eight, 1, "Rgb8", coarse), // palettes are expanded to RGB
        (ColorType::Grayscale, BitDepth::Eight, 1, "L8", coarse),
    ];
    for (color, depth, bytes_per_pixel, name, why) in cases {
        let data: Vec<u8> = (0..w * h * bytes_per_pixel).map(|i| (i % 4) as u8).collect();
        let bytes = png_bytes(w as u32, h as u32, color, depth, &data);
        assert_error(
            decode(Format::Png, &bytes),
            "Unsupported",
            &format!("unsupported PNG file: {name} image; a depth PNG must be 16-bit greyscale{why}"),
        );
    }
}

#[test]
fn masks_read_8_and_16_bit_grey_and_the_first_channel_of_colour() {
    use png::{BitDepth, ColorType};
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mask.png");
    // 4×1 each; want the first sample non-zero at pixels 1 and 3.
    let cases: [(ColorType, BitDepth, Vec<u8>); 4] = [
        (ColorType::Grayscale, BitDepth::Eight, vec![0, 1, 0, 255]),
        // 16-bit 256 has a zero low byte and 1 a zero high byte: both keep.
        (
            ColorType::Grayscale,
            BitDepth::Sixteen,
            vec![0, 0, 1, 0, 0, 0, 0, 1],
        ),
        // Green and blue do not count.
        (
            ColorType::Rgb,
            BitDepth::Eight,
            vec![0, 9, 9, 5, 0, 0, 0, 255, 255, 7, 0, 0],
        ),
        (
            ColorType::GrayscaleAlpha,
            BitDepth::Eight,
            vec![0, 255, 3, 0, 0, 255, 4, 0],
        ),
    ];
    for (color, depth, data) in cases {
        std::fs::write(&path, png_bytes(4, 1, color, depth, &data)).unwrap();
        let mask = formats::read_mask(&path, &Limits::default()).unwrap();
        assert_eq!((mask.width, mask.height), (4, 1));
        assert_eq!(mask.keep, [false, true, false, true], "{color:?} {depth:?}");
    }
}

/// The CRC-32 of PNG chunks (ISO 3309), bit by bit.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ 0xedb8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// Issue 17: a valid 16-bit PNG whose header is rewritten to claim 8000×8000 pixels
/// (within the 512 MiB limit) made the decoder allocate the 128 MB pixel buffer before it
/// found that the file holds one row. It is refused from its length alone now: deflate
/// expands at most 1032:1.
#[test]
fn issue_17_png_that_claims_more_pixels_than_it_holds_allocates_little() {
    let mut bytes = png_bytes(1, 1, png::ColorType::Grayscale, png::BitDepth::Sixteen, &[1, 2]);
    // Signature (8), then IHDR: length (4), "IHDR" (4), width, height, ..., CRC.
    assert_eq!(&bytes[12..16], b"IHDR");
    bytes[16..20].copy_from_slice(&8000u32.to_be_bytes());
    bytes[20..24].copy_from_slice(&8000u32.to_be_bytes());
    let crc = crc32(&bytes[12..29]);
    bytes[29..33].copy_from_slice(&crc.to_be_bytes());
    let (result, largest) = largest_allocation(|| decode(Format::Png, &bytes));
    assert_error(result, "Truncated", "cannot hold the 8000x8000 image");
    assert!(largest < 16 << 20, "largest allocation {largest} bytes");
}

#[test]
fn truncated_and_garbage_pngs_are_typed_errors() {
    let values: Vec<u8> = (0..64 * 64u32)
        .flat_map(|i| ((i * 37) as u16).to_be_bytes())
        .collect();
    let bytes = png_bytes(64, 64, png::ColorType::Grayscale, png::BitDepth::Sixteen, &values);
    for cut in [0, 7, 20, 40, bytes.len() / 2, bytes.len() - 20] {
        let e = decode(Format::Png, &bytes[..cut]).unwrap_err();
        assert!(
            matches!(
                e,
                FormatError::Truncated {
                    format: Format::Png,
                    ..
                }
            ),
            "cut at {cut}: {e:?}"
        );
        let text = e.to_string();
        assert!(text.starts_with("truncated PNG file: "), "{text}");
        assert!(text.contains("end of file"), "{text}");
    }
    let mut wrong = bytes.clone();
    wrong[1] = b'Q';
    assert_error(decode(Format::Png, &wrong), "Invalid", "invalid PNG file: ");
    assert_error(decode(Format::Png, &wrong), "Invalid", "PNG signature");
}
