//! [`Named`]: clap's value parser for voxray's enumerated options.

use std::ffi::OsStr;
use std::marker::PhantomData;

use clap::builder::{PossibleValue, TypedValueParser};
use clap::error::ErrorKind;
use clap::ValueEnum;

/// The value parser of every enumerated option: the enum's names (and
/// aliases), listed in `--help`, and one line naming the option when a
/// value is not one of them.
#[derive(Clone)]
pub struct Named<T>(PhantomData<T>);

impl<T> Named<T> {
    pub fn new() -> Self {
        Named(PhantomData)
    }
}

impl<T: ValueEnum + Clone + Send + Sync + 'static> TypedValueParser for Named<T> {
    type Value = T;

    fn parse_ref(
        &self,
        _cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &OsStr,
    ) -> Result<T, clap::Error> {
        let text = value.to_string_lossy();
        T::from_str(text.trim(), false).map_err(|_| {
            let flag = arg
                .and_then(|a| a.get_long())
                .map_or("value".to_string(), |l| format!("--{l}"));
            let names: Vec<String> = T::value_variants()
                .iter()
                .filter_map(|v| v.to_possible_value())
                .map(|p| p.get_name().to_string())
                .collect();
            clap::Error::raw(
                ErrorKind::InvalidValue,
                format!("unknown {flag} '{text}' (one of {})\n", names.join(", ")),
            )
        })
    }

    fn possible_values(&self) -> Option<Box<dyn Iterator<Item = PossibleValue> + '_>> {
        Some(Box::new(
            T::value_variants()
                .iter()
                .filter_map(|v| v.to_possible_value()),
        ))
    }
}
