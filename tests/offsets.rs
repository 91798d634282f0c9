//! Every offset field is honoured per its format's spec or refused: NRRD
//! `byte skip` (attached, detached, -1 = the data end the file, decoded bytes
//! under gzip) and `line skip`, MetaImage `HeaderSize` (N, or -1), NIfTI
//! `vox_offset`; multi-member gzip reads whole. Each file here places the
//! voxels 0…23 (4×3×2 int16) behind junk that a reader ignoring the field
//! would take for data.

mod common;

use std::io::Write;
use std::path::PathBuf;

use flate2::write::GzEncoder;
use flate2::Compression;
use voxray::volume::{ReadOptions, Volume};

fn scratch(name: &str) -> PathBuf {
    common::scratch_in("offsets", name)
}

fn voxels() -> Vec<u8> {
    (0..24i16).flat_map(|v| v.to_le_bytes()).collect()
}

fn junk(n: usize) -> Vec<u8> {
    (0..n).map(|i| (i * 7 + 3) as u8).collect()
}

fn gzip(data: &[u8]) -> Vec<u8> {
    let mut gz = GzEncoder::new(Vec::new(), Compression::default());
    gz.write_all(data).unwrap();
    gz.finish().unwrap()
}

fn read(name: &str, bytes: &[u8]) -> voxray::Result<Volume> {
    let path = scratch(name);
    std::fs::write(&path, bytes).unwrap();
    Volume::read(&path, &ReadOptions::default())
}

fn assert_voxels(name: &str, bytes: &[u8]) {
    let v = read(name, bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
    let expected: Vec<f32> = (0..24).map(|i| i as f32).collect();
    assert_eq!(v.data, expected, "{name}");
}

fn refused(name: &str, bytes: &[u8], message: &str) {
    match read(name, bytes) {
        Ok(v) => panic!("{name}: read {:?}", &v.data[..4]),
        Err(e) => assert!(
            e.to_string().contains(message),
            "{name}: '{message}' not in {e}"
        ),
    }
}

fn nrrd(fields: &str, encoding: &str) -> Vec<u8> {
    format!("NRRD0004\ntype: short\ndimension: 3\nsizes: 4 3 2\nencoding: {encoding}\nendian: little\n{fields}\n")
        .into_bytes()
}

#[test]
fn nrrd_skips_are_honoured() {
    let mut f = nrrd("byte skip: 100\n", "raw");
    f.extend(junk(100));
    f.extend(voxels());
    assert_voxels("byteskip.nrrd", &f);

    let mut f = nrrd("line skip: 2\n", "raw");
    f.extend(b"first line\nsecond line\n");
    f.extend(voxels());
    assert_voxels("lineskip.nrrd", &f);

    let mut f = nrrd("line skip: 1\nbyte skip: 3\n", "raw");
    f.extend(b"a line\n");
    f.extend(junk(3));
    f.extend(voxels());
    assert_voxels("both.nrrd", &f);

    // Detached, -1: the data are the last bytes of the file.
    let mut data = junk(37);
    data.extend(voxels());
    std::fs::write(scratch("tail.raw"), &data).unwrap();
    let f = nrrd("data file: tail.raw\nbyte skip: -1\n", "raw");
    assert_voxels("tail.nhdr", &f);

    // A vector volume's tail holds every component: two a voxel here
    // (v, 0), whose magnitude is v.
    let mut data = junk(29);
    data.extend(
        (0..24i16)
            .flat_map(|v| [v, 0])
            .flat_map(|v| v.to_le_bytes()),
    );
    std::fs::write(scratch("vectail.raw"), &data).unwrap();
    let f = "NRRD0004\ntype: short\ndimension: 4\nsizes: 2 4 3 2\nencoding: raw\n\
        endian: little\ndata file: vectail.raw\nbyte skip: -1\n\n";
    assert_voxels("vectail.nhdr", f.as_bytes());

    // gzip: the byte skip counts decoded bytes.
    let mut decoded = junk(10);
    decoded.extend(voxels());
    let mut f = nrrd("byte skip: 10\n", "gzip");
    f.extend(gzip(&decoded));
    assert_voxels("gzskip.nrrd", &f);
}

#[test]
fn nrrd_skips_past_the_data_or_malformed_are_refused() {
    let mut f = nrrd("byte skip: 1000000000\n", "raw");
    f.extend(voxels());
    refused("far.nrrd", &f, "byte skip");
    let mut f = nrrd("byte skip: ten\n", "raw");
    f.extend(voxels());
    refused("word.nrrd", &f, "'byte skip: ten'");
    let mut f = nrrd("line skip: 5\n", "raw");
    f.extend(b"one\n");
    refused("lines.nrrd", &f, "line skip: 5");
    let mut f = nrrd("byte skip: -1\n", "gzip");
    f.extend(gzip(&voxels()));
    refused("gztail.nrrd", &f, "'byte skip: -1' is for raw data");
    // Under gzip the skip counts decoded bytes: 100 of 48 is past them.
    let mut f = nrrd("byte skip: 100\n", "gzip");
    f.extend(gzip(&voxels()));
    refused(
        "gzfar.nrrd",
        &f,
        "byte skip: 100 is past the end of the decoded data",
    );
}

#[test]
fn multi_member_gzip_reads_whole() {
    let all = voxels();
    let mut f = nrrd("", "gzip");
    f.extend(gzip(&all[..20]));
    f.extend(gzip(&all[20..]));
    assert_voxels("members.nrrd", &f);
}

fn metaimage(fields: &str, data_file: &str) -> Vec<u8> {
    format!("ObjectType = Image\nNDims = 3\nDimSize = 4 3 2\nElementType = MET_SHORT\n{fields}ElementDataFile = {data_file}\n")
        .into_bytes()
}

#[test]
fn metaimage_header_size_is_honoured() {
    // HeaderSize counts from the start of the file (ITK seeks there), past
    // the header: here 100 bytes of junk after it.
    let header_len = metaimage("HeaderSize = 0000\n", "LOCAL").len();
    let mut f = metaimage(&format!("HeaderSize = {:04}\n", header_len + 100), "LOCAL");
    assert_eq!(f.len(), header_len);
    f.extend(junk(100));
    f.extend(voxels());
    assert_voxels("skip.mha", &f);
    let mut f = metaimage("HeaderSize = 10\n", "LOCAL");
    f.extend(voxels());
    refused("inside.mha", &f, "inside the");
    // MetaIO skips only for a positive HeaderSize: 0 means right after.
    let mut f = metaimage("HeaderSize = 0\n", "LOCAL");
    f.extend(voxels());
    assert_voxels("zero.mha", &f);
    let mut data = junk(21);
    data.extend(voxels());
    std::fs::write(scratch("tail.dat"), &data).unwrap();
    assert_voxels("tail.mhd", &metaimage("HeaderSize = -1\n", "tail.dat"));
    let mut f = metaimage("HeaderSize = 1000000000\n", "LOCAL");
    f.extend(voxels());
    refused("far.mha", &f, "HeaderSize");
    let mut f = metaimage("HeaderSize = -7\n", "LOCAL");
    f.extend(voxels());
    refused("neg.mha", &f, "HeaderSize = -7");
    // -1 is for uncompressed data: compressed, the tail's length is unknown.
    let mut f = metaimage("HeaderSize = -1\nCompressedData = True\n", "LOCAL");
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), Compression::default());
    z.write_all(&voxels()).unwrap();
    f.extend(z.finish().unwrap());
    refused("ztail.mha", &f, "or -1 (uncompressed)");
}

/// A single-file NIfTI-1 of the voxels (int16) at `vox_offset`.
fn nifti(vox_offset: f32) -> Vec<u8> {
    common::nifti1([4, 3, 2], (4, 16), [1.0; 3], vox_offset, &voxels())
}

#[test]
fn nifti_vox_offset_is_honoured_or_refused() {
    let reference = read("ref.nii", &nifti(352.0)).unwrap();
    let far = read("far.nii", &nifti(400.0)).unwrap();
    assert_eq!(far.data, reference.data, "vox_offset 400");
    let mut sorted = reference.data.clone();
    sorted.sort_by(f32::total_cmp);
    assert_eq!(sorted, (0..24).map(|i| i as f32).collect::<Vec<_>>());
    refused("inside.nii", &nifti(348.0), "vox_offset 348 lies inside");
    refused("negative.nii", &nifti(-16.0), "vox_offset -16");
    refused("fraction.nii", &nifti(352.5), "vox_offset 352.5");
    // 0 in a single file means right after the header (niftilib, nibabel).
    let mut zero = nifti(352.0);
    zero[108..112].copy_from_slice(&0f32.to_le_bytes());
    assert_eq!(read("zero.nii", &zero).unwrap().data, reference.data);
}

/// zlib-compressed MetaImage data and gzip NIfTI are read to their end:
/// a checksum that does not match, or data the header does not describe,
/// is refused.
#[test]
fn compressed_data_are_checked_to_the_end() {
    let zlib = |data: &[u8]| {
        let mut z = flate2::write::ZlibEncoder::new(Vec::new(), Compression::default());
        z.write_all(data).unwrap();
        z.finish().unwrap()
    };
    let mut longer = voxels();
    longer.extend(junk(10));
    let mut f = metaimage("CompressedData = True\n", "LOCAL");
    f.extend(zlib(&longer));
    refused("longer.mha", &f, "more than the header");
    let mut f = metaimage("CompressedData = True\n", "LOCAL");
    let mut z = zlib(&voxels());
    let last = z.len() - 1;
    z[last] ^= 0xff; // the Adler-32
    f.extend(z);
    refused("adler.mha", &f, "corrupt");
    let mut gz = gzip(&nifti(352.0));
    let crc_at = gz.len() - 8;
    gz[crc_at] ^= 0xff;
    refused("crc.nii.gz", &gz, "checksum");
    // Padding after the last gzip member is ignored, as gzip(1) does.
    let mut padded = gzip(&nifti(352.0));
    padded.extend([0u8; 16]);
    assert!(read("padded.nii.gz", &padded).is_ok());
}

/// A gzip member whose CRC-32 does not match its data is refused, not read.
#[test]
fn gzip_trailers_are_checked() {
    let mut member = gzip(&voxels());
    let crc_at = member.len() - 8;
    member[crc_at] ^= 0xff;
    let mut f = nrrd("", "gzip");
    f.extend(member);
    refused("crc.nrrd", &f, "damaged");
}
