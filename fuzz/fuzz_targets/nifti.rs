#![no_main]
//! Fuzzes the nifti reader through `Volume::read` on a `.nii` file.

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| voxray_fuzz::read_as("v.nii", data));
