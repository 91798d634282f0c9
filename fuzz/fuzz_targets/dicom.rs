#![no_main]
//! Fuzzes the dicom reader through `Volume::read` on a `.dcm` file.

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| voxray_fuzz::read_as("v.dcm", data));
