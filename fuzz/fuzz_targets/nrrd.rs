#![no_main]
//! Fuzzes the nrrd reader through `Volume::read` on a `.nrrd` file.

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| voxray_fuzz::read_as("v.nrrd", data));
