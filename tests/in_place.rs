//! Volumes left in their files (`volume::open` with `in_place`, the reads
//! behind a render in pieces): every box of a turned file reads as the same
//! box of the volume read whole, the formats that allow it stay on disk and
//! the others are read whole, and a render in pieces of a file on disk is
//! the whole render's image, byte for byte.

mod common;

use std::path::{Path, PathBuf};

use std::sync::{Barrier, Mutex};

use voxray::volume::histogram::Histogram;
use voxray::volume::{open, open_shared, Component, ReadOptions, Share, Source, Volume, Voxels};

fn scratch(name: &str) -> PathBuf {
    common::scratch_in("in_place", name)
}

fn in_place() -> ReadOptions {
    ReadOptions {
        in_place: true,
        ..ReadOptions::default()
    }
}

/// File voxel (i, j, k) of a 3×4×5 grid: every one distinct.
fn file_value(i: usize, j: usize, k: usize) -> i16 {
    (i + 10 * j + 100 * k) as i16 - 200
}

/// i → +S, j → −L (Right), k → +P: turned, the LPS grid is 4×5×3, every
/// axis permuted and x flipped.
const TURNED: &str = "(0,0,2) (-1,0,0) (0,1.5,0)";
/// i → −P, j → +L, k → −S: the LPS grid is 4×3×5, y and z flipped.
const FLIPPED: &str = "(0,-2,0) (1,0,0) (0,0,-1.5)";

/// A big-endian i16 NRRD of 3×4×5 voxels after 13 bytes of junk (`byte
/// skip`), its axes along `directions` (NRRD `space directions`).
fn turned_nrrd(name: &str, directions: &str) -> PathBuf {
    let header = format!(
        "NRRD0004\ntype: short\ndimension: 3\nspace: left-posterior-superior\n\
        sizes: 3 4 5\nspace directions: {directions}\n\
        space origin: (10,20,30)\nendian: big\nencoding: raw\nbyte skip: 13\n\n"
    );
    let mut bytes = header.as_bytes().to_vec();
    bytes.extend([7u8; 13]);
    for k in 0..5 {
        for j in 0..4 {
            for i in 0..3 {
                bytes.extend(file_value(i, j, k).to_be_bytes());
            }
        }
    }
    let path = scratch(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

/// Every box from every voxel, of sides 1, 2, the whole and past it (the
/// clamp at the far faces), reads alike on disk and in memory, for a grid
/// turned every way and one flipped along y and z.
#[test]
fn every_box_of_a_turned_file_reads_as_in_memory() {
    let cases = [
        // LPS x runs along the file's −j: x = 0 is j = 3; y is k, z is i.
        (
            TURNED,
            [4, 5, 3],
            [(0, 0, 0), (0, 3, 0)],
            [(1, 2, 1), (1, 2, 2)],
        ),
        // x is j; y runs along −i (y = 0 is i = 2), z along −k (z = 0 is k = 4).
        (
            FLIPPED,
            [4, 3, 5],
            [(0, 0, 0), (2, 0, 4)],
            [(3, 1, 2), (1, 3, 2)],
        ),
    ];
    for (directions, dims, [at0, file0], [at1, file1]) in cases {
        let path = turned_nrrd(&format!("turned-{}.nrrd", dims[1]), directions);
        let whole = Volume::read(&path, &ReadOptions::default()).unwrap();
        let Source::Disk(stored) = open(&path, &in_place()).unwrap() else {
            panic!("a raw NRRD is left in place");
        };
        assert_eq!(whole.dims, dims);
        assert_eq!(stored.placement.dims, whole.dims);
        assert_eq!(stored.placement.spacing, whole.spacing);
        assert_eq!(stored.placement.origin, whole.origin);
        for ((x, y, z), (i, j, k)) in [(at0, file0), (at1, file1)] {
            let want = f32::from(file_value(i, j, k));
            assert_eq!(whole.at(x, y, z), want, "{directions}: ({x}, {y}, {z})");
        }
        let mut boxes = 0;
        for n in 0..60 {
            let origin = [n % dims[0], n / dims[0] % dims[1], n / (dims[0] * dims[1])];
            for size in [[1, 1, 1], [2, 2, 2], dims, [7, 2, 6], [1, 8, 1]] {
                let want = whole.read_box(origin, size).unwrap();
                let got = stored.read_box(origin, size).unwrap();
                assert_eq!(got, want, "{directions}: box {size:?} at {origin:?}");
                boxes += 1;
            }
        }
        assert_eq!(boxes, 300);
        assert!(stored.read_box([dims[0], 0, 0], [1, 1, 1]).is_err());
        assert!(whole.read_box([0, 0, dims[2]], [1, 1, 1]).is_err());
        let mut seen = Vec::new();
        stored
            .layers(&mut |z, v| seen.push((z, v.to_vec())))
            .unwrap();
        let flat: Vec<f32> = seen.into_iter().flat_map(|(_, v)| v).collect();
        assert_eq!(flat, whole.data, "{directions}");
    }
}

/// A NIfTI (single file and .hdr/.img) with `scl_slope`/`scl_inter` and
/// NaN/Inf voxels under `--nan min` and `--nan 5000`: the values, their
/// range and the count replaced are the in-memory reader's.
#[test]
fn nifti_scaling_and_the_nan_policy_apply_in_place() {
    let mut values: Vec<f32> = (0..60).map(|v| v as f32 * 0.5 - 3.0).collect();
    values[7] = f32::NAN;
    values[20] = f32::INFINITY;
    values[33] = f32::NEG_INFINITY;
    let data: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    let mut nii = common::nifti1([3, 4, 5], (16, 32), [1.0, 2.0, 3.0], 352.0, &data);
    nii[112..116].copy_from_slice(&2.5f32.to_le_bytes());
    nii[116..120].copy_from_slice(&(-1.0f32).to_le_bytes());
    let single = scratch("scaled.nii");
    std::fs::write(&single, &nii).unwrap();
    let mut hdr = nii[..348].to_vec();
    hdr[344..348].copy_from_slice(b"ni1\0");
    hdr[108..112].copy_from_slice(&0f32.to_le_bytes());
    let pair = scratch("scaled.hdr");
    std::fs::write(&pair, &hdr).unwrap();
    std::fs::write(pair.with_extension("img"), &data).unwrap();
    for path in [&single, &pair] {
        for nan in ["min", "5000"] {
            let options = ReadOptions {
                nan: voxray::volume::NanPolicy::parse(nan).unwrap(),
                ..ReadOptions::default()
            };
            let whole = Volume::read(path, &options).unwrap();
            let on_disk = ReadOptions {
                in_place: true,
                ..options
            };
            let Source::Disk(s) = open(path, &on_disk).unwrap() else {
                panic!("{}: an uncompressed NIfTI is left in place", path.display());
            };
            let what = format!("{} --nan {nan}", path.display());
            assert_eq!(
                s.read_box([0; 3], whole.dims).unwrap(),
                whole.data,
                "{what}"
            );
            assert_eq!(s.value_range(), whole.value_range(), "{what}");
            assert_eq!((s.non_finite, whole.non_finite), (3, 3), "{what}");
            // −3 · 2.5 − 1: the slope applies before the policy.
            assert_eq!(whole.data[0], -8.5, "{what}");
        }
        let refused = |o: &ReadOptions| open(path, o).err().map(|e| e.to_string());
        let whole = Volume::read(path, &ReadOptions::default()).err();
        assert_eq!(refused(&in_place()), whole.map(|e| e.to_string()));
        assert!(refused(&in_place())
            .is_some_and(|e| e.contains("3 NaN/Inf voxel(s), the first at index 7")));
    }
}

/// Processes as threads, for [`Share`]: each reduction hands every rank's
/// values to every rank once all have given theirs.
struct Threads<'a> {
    rank: usize,
    count: usize,
    slots: &'a Mutex<Vec<Vec<u64>>>,
    barrier: &'a Barrier,
}

impl Threads<'_> {
    fn reduce(&self, mine: Vec<u64>, combine: impl Fn(u64, u64) -> u64) -> Vec<u64> {
        self.slots.lock().unwrap()[self.rank] = mine;
        self.barrier.wait();
        let all = self.slots.lock().unwrap().clone();
        self.barrier.wait();
        let first = all[0].clone();
        all[1..].iter().fold(first, |acc, v| {
            acc.iter().zip(v).map(|(&a, &b)| combine(a, b)).collect()
        })
    }

    fn reduce_f64(&self, values: &mut [f64], pick: fn(f64, f64) -> f64) {
        let bits = values.iter().map(|v| v.to_bits()).collect();
        let all = self.reduce(bits, |a, b| {
            pick(f64::from_bits(a), f64::from_bits(b)).to_bits()
        });
        values
            .iter_mut()
            .zip(all)
            .for_each(|(v, b)| *v = f64::from_bits(b));
    }
}

impl Share for Threads<'_> {
    fn rank(&self) -> (usize, usize) {
        (self.rank, self.count)
    }
    fn min(&self, values: &mut [f64]) {
        self.reduce_f64(values, f64::min);
    }
    fn max(&self, values: &mut [f64]) {
        self.reduce_f64(values, f64::max);
    }
    fn sum(&self, values: &mut [u64]) {
        let all = self.reduce(values.to_vec(), |a, b| a + b);
        values.copy_from_slice(&all);
    }
}

/// Three processes sharing the scan and the histogram of a NIfTI left in
/// place (each a third of the file, its NaN/Inf voxels in the second and
/// third parts) find the whole read's range, count, first non-finite index
/// and histogram, and all refuse it alike under `--nan reject`.
#[test]
fn processes_sharing_the_passes_find_the_whole_ones() {
    let mut values: Vec<f32> = (0..60).map(|v| (v * 7 % 60) as f32 - 9.0).collect();
    values[33] = f32::NAN;
    values[50] = f32::NEG_INFINITY;
    let data: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    let nii = common::nifti1([3, 4, 5], (16, 32), [1.0, 2.0, 3.0], 352.0, &data);
    let path = scratch("shared.nii");
    std::fs::write(&path, &nii).unwrap();
    let min = ReadOptions {
        nan: voxray::volume::NanPolicy::parse("min").unwrap(),
        ..ReadOptions::default()
    };
    let whole = Volume::read(&path, &min).unwrap();
    let want = (
        whole.value_range(),
        whole.non_finite,
        Histogram::of(&whole),
        Volume::read(&path, &ReadOptions::default())
            .err()
            .map(|e| e.to_string()),
    );
    assert!(want
        .3
        .as_ref()
        .is_some_and(|e| e.contains("2 NaN/Inf voxel(s), the first at index 33")));
    let min = &min;
    let (slots, barrier) = (Mutex::new(vec![Vec::new(); 3]), Barrier::new(3));
    let ranks: Vec<_> = std::thread::scope(|scope| {
        let threads: Vec<_> = (0..3)
            .map(|rank| {
                let share = Threads {
                    rank,
                    count: 3,
                    slots: &slots,
                    barrier: &barrier,
                };
                let path = &path;
                scope.spawn(move || {
                    let on_disk = ReadOptions {
                        in_place: true,
                        ..min.clone()
                    };
                    let Ok(Source::Disk(s)) = open_shared(path, &on_disk, &share) else {
                        panic!("rank {rank}: an uncompressed NIfTI is left in place");
                    };
                    let h = Histogram::of_voxels(&s, &share).unwrap();
                    let refused = open_shared(path, &in_place(), &share).err();
                    (
                        s.value_range(),
                        s.non_finite,
                        h,
                        refused.map(|e| e.to_string()),
                    )
                })
            })
            .collect();
        threads.into_iter().map(|t| t.join().unwrap()).collect()
    });
    for (rank, got) in ranks.into_iter().enumerate() {
        assert_eq!(got, want, "rank {rank}");
    }
}

/// What stays on disk: uncompressed scalar raw (a sidecar), NRRD and
/// NIfTI; what is read whole: gzip (NRRD, NIfTI), vectors (any component),
/// MetaImage, and any file unless asked (`in_place`).
#[test]
fn in_place_where_the_format_allows() {
    let on_disk = |path: &Path, options: &ReadOptions| match open(path, options) {
        Ok(Source::Disk(_)) => true,
        Ok(Source::Memory(_)) => false,
        Err(e) => panic!("{}: {e}", path.display()),
    };
    let nrrd = turned_nrrd("kinds.nrrd", TURNED);
    assert!(on_disk(&nrrd, &in_place()));
    assert!(!on_disk(&nrrd, &ReadOptions::default()));
    let sidecar = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/ct_heart_tiny_mayavi/ct_heart_tiny_mayavi.json");
    assert!(on_disk(&sidecar, &in_place()));
    let gz = scratch("kinds.nrrd.gz.nrrd");
    let text = std::fs::read(&nrrd).unwrap();
    let at = text.windows(2).position(|w| w == b"\n\n").unwrap() + 2;
    let mut gzip = text[..at].to_vec();
    let header = String::from_utf8(gzip.clone()).unwrap();
    gzip = header
        .replace("encoding: raw", "encoding: gzip")
        .replace("byte skip: 13\n", "")
        .into_bytes();
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    std::io::Write::write_all(&mut enc, &text[at + 13..]).unwrap();
    gzip.extend(enc.finish().unwrap());
    std::fs::write(&gz, gzip).unwrap();
    assert!(!on_disk(&gz, &in_place()));
    let vector = scratch("vector.nrrd");
    let mut v = b"NRRD0004\ntype: float\ndimension: 4\nsizes: 2 2 2 2\nencoding: raw\n\n".to_vec();
    v.extend([0u8; 64]);
    std::fs::write(&vector, v).unwrap();
    assert!(!on_disk(&vector, &in_place()));
    let second = ReadOptions {
        component: Component::Index(1),
        ..in_place()
    };
    assert!(!on_disk(&vector, &second));
    assert!(open(&nrrd, &second).is_err(), "a scalar has no component 1");
    let mha = scratch("kinds.mha");
    let mut m = b"ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\n\
        ElementDataFile = LOCAL\n"
        .to_vec();
    m.extend([1u8; 8]);
    std::fs::write(&mha, m).unwrap();
    assert!(!on_disk(&mha, &in_place()));
    let data = [0u8; 60 * 4];
    let nii = common::nifti1([3, 4, 5], (16, 32), [1.0; 3], 352.0, &data);
    let niigz = scratch("kinds.nii.gz");
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    std::io::Write::write_all(&mut enc, &nii).unwrap();
    std::fs::write(&niigz, enc.finish().unwrap()).unwrap();
    assert!(!on_disk(&niigz, &in_place()));
    std::fs::write(niigz.with_extension(""), &nii).unwrap();
    assert!(on_disk(&niigz.with_extension(""), &in_place()));
}

/// `voxray render` of a file in pieces (`--device-memory`) reads it in
/// place and writes the whole render's PNG, byte for byte, for composite
/// (shaded, the brick ranges gathered over the pieces first) and MIP.
#[test]
fn a_render_in_pieces_from_disk_is_the_whole_render() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/density_xray_1jzv/density_xray_1jzv.json");
    let path = path.to_str().unwrap();
    for mode in ["composite", "mip"] {
        let whole = scratch(&format!("whole-{mode}.png"));
        let pieces = scratch(&format!("pieces-{mode}.png"));
        let base = ["render", path, "--mode", mode, "--size", "96x80", "-q"];
        let run = |extra: &[&str], out: &Path| {
            let mut args = base.to_vec();
            args.extend_from_slice(extra);
            args.extend(["--stats", "-o", out.to_str().unwrap()]);
            let done = common::voxray(&args);
            let err = String::from_utf8_lossy(&done.stderr);
            assert!(done.status.success(), "{mode} {extra:?}: {err}");
            serde_json::from_slice::<serde_json::Value>(&done.stdout).unwrap()
        };
        let a = run(&[], &whole);
        let b = run(&["--device-memory", "1MiB"], &pieces);
        assert_eq!(a["in_place"], false, "{mode}");
        assert_eq!(b["in_place"], true, "{mode}");
        assert!(
            b["pieces"].as_u64().unwrap() >= 8,
            "{mode}: {}",
            b["pieces"]
        );
        assert!(b["host_peak_bytes"].as_u64().unwrap() > 0, "{mode}");
        let (a, b) = (
            std::fs::read(&whole).unwrap(),
            std::fs::read(&pieces).unwrap(),
        );
        assert!(a == b, "{mode}: the PNGs differ");
    }
}

/// `Volume::read` always reads into memory, even with options asking for
/// a file left in place (a render in pieces calls `open` for that).
#[test]
fn volume_read_is_whole_whatever_the_options_ask() {
    let path = turned_nrrd("read_whole.nrrd", TURNED);
    assert!(open(&path, &in_place()).unwrap().in_memory().is_none());
    let whole = Volume::read(&path, &ReadOptions::default()).unwrap();
    assert_eq!(Volume::read(&path, &in_place()).unwrap(), whole);
}
