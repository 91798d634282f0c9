//! `named_enum!`: an enum whose every variant has a fixed `u32` value, a
//! name and a one-line help, defined once. It gives `ALL`, `name()`,
//! `parse()` and clap's `ValueEnum` (so the command line offers exactly
//! these names, with their help) from the same list.

macro_rules! named_enum {
    (
        $(#[$meta:meta])*
        $vis:vis enum $T:ident {
            $(
                $(#[$vmeta:meta])*
                $V:ident = $id:expr => $name:literal $(| $alias:literal)* : $help:literal
            ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[repr(u32)]
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        $vis enum $T {
            $( $(#[$vmeta])* $V = $id ),+
        }

        impl $T {
            /// Every variant, in declaration order.
            pub const ALL: [$T; [$(stringify!($V)),+].len()] = [$($T::$V),+];

            /// The name the command line and `--stats` use.
            pub fn name(self) -> &'static str {
                match self {
                    $($T::$V => $name),+
                }
            }

            /// The variant of a name (or alias), if any.
            pub fn parse(s: &str) -> Option<$T> {
                match s {
                    $($name $(| $alias)* => Some($T::$V),)+
                    _ => None,
                }
            }
        }

        impl clap::ValueEnum for $T {
            fn value_variants<'a>() -> &'a [Self] {
                &Self::ALL
            }

            fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
                Some(match self {
                    $($T::$V => clap::builder::PossibleValue::new($name)
                        .help($help)
                        $(.alias($alias))*,)+
                })
            }
        }
    };
}
