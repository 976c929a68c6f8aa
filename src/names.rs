//! Named choices (methods, laws, dynamics): one enum each, spelled the same way in experiment
//! files, on the command line, in summaries and in error messages.
//!
//! [`named_enum!`] gives an enum `as_str`, `ALL`, `Display`, `FromStr` (which the command line's
//! value parsers use) and serde both ways, all from one list of names, and a refusal that lists
//! the choices:
//! `"rk45" is not a method (euler, rk4, …)`. Choices order by name, as their text does.

/// Defines a `Copy` enum whose variants have the given snake_case names; `$what` names the
/// kind of thing in error messages.
macro_rules! named_enum {
    (@join $first:literal $(, $rest:literal)*) => { concat!($first $(, " | ", $rest)*) };
    ($(#[$meta:meta])* $vis:vis enum $name:ident ($what:literal) {
        $($(#[$vmeta:meta])* $variant:ident = $text:literal),+ $(,)?
    }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        $vis enum $name {
            $($(#[$vmeta])* $variant),+
        }

        impl $name {
            /// Every choice, in the documented order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The name used in files, flags and summaries.
            pub fn as_str(&self) -> &'static str {
                match self {
                    $($name::$variant => $text),+
                }
            }

            /// The names, `|`-separated, as the key reference and `--help` list them (a
            /// constant, for tables built at compile time).
            pub const NAMES: &'static str = named_enum!(@join $($text),+);

            /// The names, comma-separated (for messages and help).
            pub fn choices() -> String {
                Self::ALL.iter().map(|v| v.as_str()).collect::<Vec<_>>().join(", ")
            }
        }

        // Ordered by name, so tables keyed by a choice sort as their text does.
        impl PartialOrd for $name {
            fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
                Some(self.cmp(other))
            }
        }

        impl Ord for $name {
            fn cmp(&self, other: &Self) -> std::cmp::Ordering {
                self.as_str().cmp(other.as_str())
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.as_str())
            }
        }

        impl std::str::FromStr for $name {
            type Err = $crate::error::ConfigError;
            fn from_str(s: &str) -> Result<Self, Self::Err> {
                match s {
                    $($text => Ok($name::$variant),)+
                    other => Err($crate::error::ConfigError::new(format!(
                        "\"{other}\" is not a {} ({})",
                        $what,
                        Self::choices()
                    ))),
                }
            }
        }

        impl serde::Serialize for $name {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.as_str())
            }
        }

        impl<'de> serde::Deserialize<'de> for $name {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let s = String::deserialize(d)?;
                s.parse().map_err(serde::de::Error::custom)
            }
        }

    };
}

pub(crate) use named_enum;

#[cfg(test)]
mod tests {
    use crate::integrate::Method;

    #[test]
    fn the_listed_names_are_the_choices_in_order() {
        let names: Vec<&str> = Method::ALL.iter().map(|m| m.as_str()).collect();
        assert_eq!(Method::NAMES, names.join(" | "));
        assert_eq!(Method::choices(), names.join(", "));
    }
}
