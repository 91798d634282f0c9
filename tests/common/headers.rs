//! Structured hostile files: well-formed headers of every reader whose size
//! and offset fields are drawn from the values that break arithmetic (zero,
//! 2^31, 2^32, 2^63, u64::MAX, inside the header, past the file) or from
//! small honest ones, followed by data written exactly where the header says
//! — or a byte short of it. Each case knows what a correct reader must do:
//! read exactly these voxels, or refuse. One generator serves
//! `tests/structured.rs` (a seeded stream of cases) and the fuzz target
//! `headers` (libFuzzer's bytes), which include this file by path.

use std::io::Write;
use std::time::{Duration, Instant};

use voxray::volume::{open, ReadOptions, Volume, Voxels};

/// Draws numbers from a byte string (a fuzzer's input or a seeded stream);
/// zeros once it runs out, so every input makes a case.
pub struct Choices<'a>(pub &'a [u8]);

impl Choices<'_> {
    fn next(&mut self) -> u64 {
        let n = self.0.len().min(8);
        let mut b = [0u8; 8];
        b[..n].copy_from_slice(&self.0[..n]);
        self.0 = &self.0[n..];
        u64::from_le_bytes(b)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    fn pick<T: Copy>(&mut self, from: &[T]) -> T {
        from[self.below(from.len() as u64) as usize]
    }
    fn one_in(&mut self, n: u64) -> bool {
        self.below(n) == 0
    }
}

/// Sides no reader may accept: empty, or whose product overflows a 32-bit or
/// 64-bit count (or just exceeds what a header-only file holds).
const HOSTILE_SIDES: [u64; 6] = [0, 1 << 31, 1 << 32, (1 << 32) + 1, 1 << 63, u64::MAX];
/// Skips past the end of any test file.
const HOSTILE_SKIPS: [u64; 4] = [1 << 31, 1 << 32, 1 << 63, u64::MAX];
/// Honest skips, in bytes of junk before the data.
const SKIPS: [u64; 5] = [0, 1, 7, 100, 349];

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Format {
    Nrrd,
    NrrdGzip,
    MetaImage,
    Nifti1,
    Sidecar,
}

#[derive(Clone, Copy, Debug)]
enum Type {
    U8,
    I16,
    F32,
}

/// Where the header says the data start.
#[derive(Clone, Copy, Debug)]
enum Place {
    /// Right after the header (no offset field).
    Follows,
    /// After this many bytes of junk (NRRD byte skip, MetaImage HeaderSize,
    /// NIfTI vox_offset, sidecar header_bytes).
    Skip(u64),
    /// A skip no file here reaches.
    Past(u64),
    /// An absolute offset inside the header itself (MetaImage `HeaderSize`,
    /// NIfTI `vox_offset`): data read from there would be header bytes.
    Inside(u64),
    /// The last bytes of the file (NRRD `byte skip: -1`, `HeaderSize = -1`).
    AtEnd,
}

/// One generated file set: `files[0]` is read.
pub struct Case {
    pub files: Vec<(&'static str, Vec<u8>)>,
    /// The voxels (sorted: readers may turn axes) a correct reader returns,
    /// or None where it must refuse.
    pub expect: Option<Vec<f32>>,
    pub what: String,
}

impl Case {
    /// Writes the files into `dir` and reads the first: Ok(true) read as
    /// expected, Ok(false) refused as expected, Err what went wrong.
    pub fn check(&self, dir: &std::path::Path) -> Result<bool, String> {
        for (name, bytes) in &self.files {
            std::fs::write(dir.join(name), bytes).map_err(|e| e.to_string())?;
        }
        let path = dir.join(self.files[0].0);
        let started = Instant::now();
        let read = std::panic::catch_unwind(|| Volume::read(&path, &ReadOptions::default()))
            .map_err(|_| "panicked".to_string())?;
        if started.elapsed() > Duration::from_secs(1) {
            return Err(format!("took {:?}", started.elapsed()));
        }
        same_in_place(&path, &read)?;
        match (read, &self.expect) {
            (Ok(v), Some(expect)) => {
                let mut got = v.data;
                got.sort_by(f32::total_cmp);
                (&got == expect).then_some(true).ok_or_else(|| {
                    format!(
                        "wrong voxels: {:?}… for {:?}…",
                        &got[..3.min(got.len())],
                        &expect[..3.min(expect.len())]
                    )
                })
            }
            (Ok(v), None) => Err(format!(
                "accepted: {:?} {:?}…",
                v.dims,
                &v.data[..v.data.len().min(3)]
            )),
            (Err(e), Some(_)) => Err(format!("refused a valid file: {e}")),
            (Err(e), None) if e.to_string().contains('\n') => {
                Err(format!("message of several lines: {e}"))
            }
            (Err(_), None) => Ok(false),
        }
    }
}

/// The file at `path` opened with its voxels left in place (where the
/// format allows; read whole otherwise) must give what `read` gave: the same
/// grid and voxels, or the same refusal, within a second.
fn same_in_place(path: &std::path::Path, read: &voxray::Result<Volume>) -> Result<(), String> {
    let options = ReadOptions {
        in_place: true,
        ..ReadOptions::default()
    };
    let started = Instant::now();
    let opened = std::panic::catch_unwind(|| {
        let source = open(path, &options)?;
        let dims = source.dims();
        Ok::<_, voxray::Error>((dims, source.read_box([0; 3], dims)?))
    })
    .map_err(|_| "panicked in place".to_string())?;
    if started.elapsed() > Duration::from_secs(1) {
        return Err(format!("took {:?} in place", started.elapsed()));
    }
    match (read, opened) {
        (Ok(v), Ok((dims, data))) if dims == v.dims && data == v.data => Ok(()),
        (Ok(_), Ok(_)) => Err("other voxels in place".into()),
        (Err(a), Err(b)) if a.to_string() == b.to_string() => Ok(()),
        (Err(a), Err(b)) => Err(format!("refused otherwise in place: {b} (whole: {a})")),
        (Ok(_), Err(e)) => Err(format!("refused in place: {e}")),
        (Err(e), Ok(_)) => Err(format!("read in place, refused whole: {e}")),
    }
}

fn junk(n: u64) -> Vec<u8> {
    (0..n).map(|i| (i * 7 + 3) as u8).collect()
}

/// Voxel i's value, exact in f32 for every type.
fn value(ty: Type, i: u64) -> f32 {
    let v = ((i * 37 + 11) % 251) as f32;
    match ty {
        Type::U8 => v,
        Type::I16 => v - 125.0,
        Type::F32 => v * 0.5 - 60.0,
    }
}

fn encode(ty: Type, values: &[f32]) -> Vec<u8> {
    values
        .iter()
        .flat_map(|&v| match ty {
            Type::U8 => vec![v as u8],
            Type::I16 => (v as i16).to_le_bytes().to_vec(),
            Type::F32 => v.to_le_bytes().to_vec(),
        })
        .collect()
}

fn gzip(data: &[u8]) -> Vec<u8> {
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    gz.write_all(data).expect("in memory");
    gz.finish().expect("in memory")
}

/// Draws a case.
pub fn case(c: &mut Choices) -> Case {
    use Format::*;
    let format = c.pick(&[Nrrd, NrrdGzip, MetaImage, Nifti1, Sidecar]);
    let ty = c.pick(&[Type::U8, Type::I16, Type::F32]);
    let mut dims = [1 + c.below(4), 1 + c.below(4), 1 + c.below(3)];
    let mut ok = true;
    if c.one_in(4) {
        dims[c.below(3) as usize] = if format == Nifti1 {
            c.pick(&[0, u16::MAX as u64, i16::MAX as u64, (i16::MAX as u64) << 1])
        } else {
            c.pick(&HOSTILE_SIDES)
        };
        ok = false;
    }
    let place = match c.below(5) {
        0 | 1 => Place::Skip(c.pick(&SKIPS)),
        2 if matches!(format, Nrrd | NrrdGzip | MetaImage) => Place::AtEnd,
        3 if c.one_in(2) => Place::Past(c.pick(&HOSTILE_SKIPS)),
        3 if matches!(format, MetaImage | Nifti1) => Place::Inside(c.pick(&[0, 10, 100, 348])),
        _ => Place::Follows,
    };
    // A skip past the file, or gzip data sought from the end of the file
    // (teem allows -1 for raw data only), must be refused.
    let refused = match place {
        Place::Past(_) => true,
        // HeaderSize 0 is "right after the header" in MetaIO; vox_offset 0 in
        // a single file means 352 (niftilib, nibabel).
        Place::Inside(0) => false,
        Place::Inside(_) => true,
        Place::AtEnd => format == NrrdGzip,
        _ => false,
    };
    ok &= !refused;
    let voxels = if ok { dims.iter().product() } else { 5 };
    let values: Vec<f32> = (0..voxels).map(|i| value(ty, i)).collect();
    let mut data = encode(ty, &values);
    // Data read from the end of the file cannot be short of it: a byte fewer
    // moves where they start, not whether they are there.
    let short = c.one_in(5) && !matches!(place, Place::AtEnd);
    if short {
        data.truncate(data.len() - 1 - c.below(data.len() as u64) as usize);
        ok = false;
    }
    let lines = if format == Nrrd || format == NrrdGzip {
        c.below(3)
    } else {
        0
    };
    // Gzip in one member, or two split anywhere (the first may be empty).
    let split = (!c.one_in(2)).then(|| c.below(data.len() as u64 + 1) as usize);
    let what = format!("{format:?} {ty:?} {dims:?} {place:?} short={short} lines={lines}");
    let files = match format {
        Nrrd | NrrdGzip => nrrd(format == NrrdGzip, ty, dims, place, lines, &data, split),
        MetaImage => metaimage(ty, dims, place, &data),
        Nifti1 => nifti1(ty, dims, place, &data),
        Sidecar => sidecar(ty, dims, place, &data),
    };
    let mut expect = values;
    expect.sort_by(f32::total_cmp);
    Case {
        files,
        expect: ok.then_some(expect),
        what,
    }
}

fn nrrd_type(ty: Type) -> &'static str {
    match ty {
        Type::U8 => "uchar",
        Type::I16 => "short",
        Type::F32 => "float",
    }
}

/// NRRD: line skips are junk lines before the payload; a byte skip counts
/// bytes of the decoded data under gzip (teem), which may come as two members.
fn nrrd(
    gz: bool,
    ty: Type,
    dims: [u64; 3],
    place: Place,
    lines: u64,
    data: &[u8],
    split: Option<usize>,
) -> Vec<(&'static str, Vec<u8>)> {
    let (skip_field, skip) = match place {
        Place::Follows => (String::new(), 0),
        Place::Skip(n) => (format!("byte skip: {n}\n"), n),
        Place::Past(n) => (format!("byte skip: {n}\n"), 0),
        Place::Inside(_) => (String::new(), 0),
        Place::AtEnd => ("byte skip: -1\n".to_string(), 3),
    };
    let line_field = if lines > 0 {
        format!("line skip: {lines}\n")
    } else {
        String::new()
    };
    let encoding = if gz { "gzip" } else { "raw" };
    let mut file = format!(
        "NRRD0004\ntype: {}\ndimension: 3\nsizes: {} {} {}\nencoding: {encoding}\nendian: little\n{line_field}{skip_field}\n",
        nrrd_type(ty),
        dims[0],
        dims[1],
        dims[2]
    )
    .into_bytes();
    for l in 0..lines {
        file.extend(format!("junk line {l}\n").bytes());
    }
    let mut payload = junk(skip);
    payload.extend_from_slice(data);
    if gz {
        match split {
            Some(at) => {
                let at = at.min(payload.len());
                file.extend(gzip(&payload[..at]));
                file.extend(gzip(&payload[at..]));
            }
            None => file.extend(gzip(&payload)),
        }
    } else {
        file.extend(payload);
    }
    vec![("h.nrrd", file)]
}

/// MetaImage: `HeaderSize` counts from the start of the file, so the header
/// text is grown until the number it carries lands past itself.
fn metaimage(ty: Type, dims: [u64; 3], place: Place, data: &[u8]) -> Vec<(&'static str, Vec<u8>)> {
    let element = match ty {
        Type::U8 => "MET_UCHAR",
        Type::I16 => "MET_SHORT",
        Type::F32 => "MET_FLOAT",
    };
    let text = |size: Option<String>| {
        let size = size
            .map(|s| format!("HeaderSize = {s}\n"))
            .unwrap_or_default();
        format!(
            "ObjectType = Image\nNDims = 3\nDimSize = {} {} {}\nElementType = {element}\nBinaryDataByteOrderMSB = False\n{size}ElementDataFile = LOCAL\n",
            dims[0], dims[1], dims[2]
        )
    };
    let (header, skip) = match place {
        Place::Follows => (text(None), 0),
        Place::AtEnd => (text(Some("-1".into())), 3),
        Place::Past(n) | Place::Inside(n) => (text(Some(n.to_string())), 0),
        Place::Skip(n) => {
            let mut base = text(Some("0".into())).len() as u64;
            while text(Some((base + n).to_string())).len() as u64 != base {
                base = text(Some((base + n).to_string())).len() as u64;
            }
            (text(Some((base + n).to_string())), n)
        }
    };
    let mut file = header.into_bytes();
    file.extend(junk(skip));
    file.extend_from_slice(data);
    vec![("h.mha", file)]
}

/// NIfTI-1 single file, no scaling, no qform/sform; `vox_offset` past the
/// 352 bytes of header and extension flag.
fn nifti1(ty: Type, dims: [u64; 3], place: Place, data: &[u8]) -> Vec<(&'static str, Vec<u8>)> {
    let (code, bits): (i16, i16) = match ty {
        Type::U8 => (2, 8),
        Type::I16 => (4, 16),
        Type::F32 => (16, 32),
    };
    let (offset, skip) = match place {
        Place::Skip(n) => (352.0 + n as f32, n),
        Place::Past(n) | Place::Inside(n) => (n as f32, 0),
        _ => (352.0, 0),
    };
    let mut h = vec![0u8; 352];
    h[0..4].copy_from_slice(&348i32.to_le_bytes());
    let dim = [
        3,
        dims[0] as i16,
        dims[1] as i16,
        dims[2] as i16,
        1,
        1,
        1,
        1,
    ];
    for (i, d) in dim.iter().enumerate() {
        h[40 + 2 * i..42 + 2 * i].copy_from_slice(&d.to_le_bytes());
    }
    h[70..72].copy_from_slice(&code.to_le_bytes());
    h[72..74].copy_from_slice(&bits.to_le_bytes());
    for i in 0..8 {
        h[76 + 4 * i..80 + 4 * i].copy_from_slice(&1f32.to_le_bytes());
    }
    h[108..112].copy_from_slice(&offset.to_le_bytes());
    h[344..348].copy_from_slice(b"n+1\0");
    h.extend(junk(skip));
    h.extend_from_slice(data);
    vec![("h.nii", h)]
}

/// A JSON sidecar beside its raw file; `header_bytes` of junk lead the data.
fn sidecar(ty: Type, dims: [u64; 3], place: Place, data: &[u8]) -> Vec<(&'static str, Vec<u8>)> {
    let dtype = match ty {
        Type::U8 => "uint8",
        Type::I16 => "int16",
        Type::F32 => "float32",
    };
    let (skip_field, skip) = match place {
        Place::Skip(n) => (n, n),
        Place::Past(n) => (n, 0),
        _ => (0, 0),
    };
    let json = format!(
        "{{\"raw_file\": \"v.raw\", \"dims_xyz\": [{}, {}, {}], \"dtype\": \"{dtype}\", \"header_bytes\": {skip_field}}}",
        dims[0], dims[1], dims[2]
    );
    let mut raw = junk(skip);
    raw.extend_from_slice(data);
    vec![("h.json", json.into_bytes()), ("v.raw", raw)]
}
