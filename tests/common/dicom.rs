//! Small DICOM files written with dicom-rs, for the reader's tests: one
//! slice of 4 × 3 uint16 pixels, explicit VR little endian (or another
//! syntax), with every element the reader uses, each replaceable or
//! removable.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use dicom_core::value::DataSetSequence;
use dicom_core::{DataElement, PrimitiveValue, VR};
use dicom_dictionary_std::tags;
use dicom_object::{FileMetaTableBuilder, InMemDicomObject, Tag};

pub const COLUMNS: usize = 4;
pub const ROWS: usize = 3;

type Elements = Vec<(Tag, VR, String)>;
/// Elements given as text: (tag, VR, value).
pub type Given<'a> = &'a [(Tag, VR, &'a str)];
/// One frame's functional groups: (inner sequence, its one item's elements).
pub type FrameGroups<'a> = &'a [(Tag, Given<'a>)];

pub struct Dicom {
    elements: Elements,
    /// Functional groups: (outer sequence, inner sequence, the inner item's
    /// elements), each sequence of one item.
    groups: Vec<(Tag, Tag, Elements)>,
    /// Per-frame functional groups, one item a frame: each frame's (inner
    /// sequence, its one item's elements).
    frames: Vec<Vec<(Tag, Elements)>>,
    pub pixels: Vec<u8>,
    /// Whether a Pixel Data element is written at all.
    pixel_data: bool,
    syntax: &'static str,
}

impl Dicom {
    /// A slice at z (mm) of `series`: Pixel Spacing 0.7\0.5 (rows 0.7 mm
    /// apart, columns 0.5), axial, pixel (i, j) = 100·z + 10·j + i.
    pub fn slice(z: f64, series: &str) -> Dicom {
        let values: Vec<u16> = (0..ROWS * COLUMNS)
            .map(|p| (100.0 * z) as u16 + 10 * (p / COLUMNS) as u16 + (p % COLUMNS) as u16)
            .collect();
        let elements = vec![
            (
                tags::SOP_CLASS_UID,
                VR::UI,
                "1.2.840.10008.5.1.4.1.1.4".to_string(),
            ),
            (tags::SERIES_INSTANCE_UID, VR::UI, series.to_string()),
            (tags::SERIES_DESCRIPTION, VR::LO, format!("series {series}")),
            (tags::IMAGE_POSITION_PATIENT, VR::DS, format!("0\\0\\{z}")),
            (
                tags::IMAGE_ORIENTATION_PATIENT,
                VR::DS,
                "1\\0\\0\\0\\1\\0".into(),
            ),
            (tags::SAMPLES_PER_PIXEL, VR::US, "1".into()),
            (tags::ROWS, VR::US, ROWS.to_string()),
            (tags::COLUMNS, VR::US, COLUMNS.to_string()),
            (tags::PIXEL_SPACING, VR::DS, "0.7\\0.5".into()),
            (tags::BITS_ALLOCATED, VR::US, "16".into()),
            (tags::PIXEL_REPRESENTATION, VR::US, "0".into()),
        ];
        Dicom {
            elements,
            groups: Vec::new(),
            frames: Vec::new(),
            pixels: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
            pixel_data: true,
            syntax: "1.2.840.10008.1.2.1",
        }
    }

    /// Sets (or adds) one element, given as its text.
    pub fn set(mut self, tag: Tag, vr: VR, value: &str) -> Dicom {
        self.elements.retain(|e| e.0 != tag);
        self.elements.push((tag, vr, value.to_string()));
        self
    }

    /// Adds `elements` inside `inner` inside `outer` (an enhanced file's
    /// functional groups: e.g. Shared Functional Groups → Pixel Measures).
    pub fn group(mut self, (outer, inner): (Tag, Tag), elements: &[(Tag, VR, &str)]) -> Dicom {
        let elements = elements.iter().map(|&(t, v, s)| (t, v, s.to_string()));
        self.groups.push((outer, inner, elements.collect()));
        self
    }

    /// Per-frame functional groups of several frames (replacing any given
    /// by `group`): for each frame, (inner sequence, its elements).
    pub fn per_frame(mut self, frames: &[FrameGroups]) -> Dicom {
        let owned =
            |e: &[(Tag, VR, &str)]| e.iter().map(|&(t, v, s)| (t, v, s.to_string())).collect();
        self.frames = frames
            .iter()
            .map(|groups| groups.iter().map(|&(inner, e)| (inner, owned(e))).collect())
            .collect();
        self
    }

    /// Written in another transfer syntax (dicom-rs encodes the data set).
    pub fn syntax(mut self, uid: &'static str) -> Dicom {
        self.syntax = uid;
        self
    }

    pub fn without_pixel_data(mut self) -> Dicom {
        self.pixel_data = false;
        self
    }

    pub fn remove(mut self, tag: Tag) -> Dicom {
        self.elements.retain(|e| e.0 != tag);
        self
    }

    pub fn write(&self, path: &Path) {
        let mut obj = data_set(&self.elements);
        let sequence = |tag, item| DataElement::new(tag, VR::SQ, DataSetSequence::from(vec![item]));
        // One item for each outer sequence, holding every inner one given for it.
        let mut outers: Vec<Tag> = Vec::new();
        for g in &self.groups {
            if !outers.contains(&g.0) {
                outers.push(g.0);
            }
        }
        for outer in outers {
            let inner = self.groups.iter().filter(|g| g.0 == outer);
            let item = inner.map(|(_, tag, elements)| sequence(*tag, data_set(elements)));
            obj.put(sequence(outer, InMemDicomObject::from_element_iter(item)));
        }
        if !self.frames.is_empty() {
            let items = self.frames.iter().map(|groups| {
                let inner = groups.iter().map(|(tag, e)| sequence(*tag, data_set(e)));
                InMemDicomObject::from_element_iter(inner)
            });
            let seq = DataSetSequence::from(items.collect::<Vec<_>>());
            obj.put(DataElement::new(
                tags::PER_FRAME_FUNCTIONAL_GROUPS_SEQUENCE,
                VR::SQ,
                seq,
            ));
        }
        if self.pixel_data {
            let pixels = PrimitiveValue::from(self.pixels.clone());
            obj.put(DataElement::new(tags::PIXEL_DATA, VR::OB, pixels));
        }
        let meta = FileMetaTableBuilder::new()
            .transfer_syntax(self.syntax)
            .media_storage_sop_class_uid("1.2.840.10008.5.1.4.1.1.4")
            .media_storage_sop_instance_uid(format!("1.2.3.{}", path.display().to_string().len()));
        obj.with_meta(meta)
            .expect("a file meta group")
            .write_to_file(path)
            .expect("the DICOM file is written");
    }
}

fn data_set(elements: &Elements) -> InMemDicomObject {
    let mut obj = InMemDicomObject::new_empty();
    for (tag, vr, text) in elements {
        let value = match vr {
            VR::US => PrimitiveValue::from(text.parse::<u16>().expect("a US value")),
            _ => PrimitiveValue::from(text.as_str()),
        };
        obj.put(DataElement::new(*tag, *vr, value));
    }
    obj
}

/// Where a written file's Pixel Data element starts (the builder's pixels
/// never hold its tag's bytes).
fn pixel_data_at(bytes: &[u8]) -> usize {
    bytes
        .windows(4)
        .rposition(|w| w == [0xE0, 0x7F, 0x10, 0x00])
        .expect("a Pixel Data element")
}

/// Overwrites the Pixel Data element's declared length in a written file.
pub fn patch_pixel_length(path: &Path, length: u32) {
    let mut bytes = std::fs::read(path).unwrap();
    let at = pixel_data_at(&bytes);
    bytes[at + 8..at + 12].copy_from_slice(&length.to_le_bytes());
    std::fs::write(path, bytes).unwrap();
}

/// Inserts `extra` before the Pixel Data element of a written file.
pub fn insert_before_pixels(path: &Path, extra: &[u8]) {
    let mut bytes = std::fs::read(path).unwrap();
    let at = pixel_data_at(&bytes);
    bytes.splice(at..at, extra.iter().copied());
    std::fs::write(path, bytes).unwrap();
}

/// A fresh folder `test` under the scratch `area`, holding `slices` as
/// `name` → file.
pub fn folder(area: &str, test: &str, slices: &[(&str, Dicom)]) -> PathBuf {
    let dir = super::scratch_in(area, test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for (name, d) in slices {
        d.write(&dir.join(name));
    }
    dir
}

/// The one-line refusal of `path`, within a second.
pub fn refused(path: &Path, options: &voxray::volume::ReadOptions) -> String {
    let started = Instant::now();
    let err = match voxray::volume::Volume::read(path, options) {
        Ok(v) => panic!("{}: read {:?}", path.display(), v.dims),
        Err(e) => e.to_string(),
    };
    assert!(started.elapsed() < Duration::from_secs(1), "{err}");
    assert!(!err.contains('\n'), "one line: {err}");
    err
}
