//! An enum's text names from its serde derive alone: [`variant_name`] prints a unit variant as serde names it (its
//! `rename`s and `rename_all` applied) and [`from_variant_name`] parses a name (or one of its `alias`es) the same
//! way, so an enum that is written to files, printed in tables and parsed from text keeps its names in one place,
//! the derive, and `as_str` cannot drift from what files hold.

use serde::Serialize;
use serde::de::DeserializeOwned;
use serde::de::IntoDeserializer;
use serde::ser::{Impossible, Serializer};

/// The name serde gives the unit variant `value` (`"turn_left"`, `"mcap+rerun"`).
///
/// # Panics
/// When `value` is not a unit variant of an enum deriving `Serialize`: a programming error, found by every test
/// that prints the type.
pub fn variant_name<T: Serialize>(value: &T) -> &'static str {
    match value.serialize(NameOf) {
        Ok(name) => name,
        Err(NotUnitVariant) => panic!("variant_name takes unit variants of enums only"),
    }
}

/// The variant serde reads `name` as (aliases included), if it is one.
pub fn from_variant_name<T: DeserializeOwned>(name: &str) -> Option<T> {
    let de: serde::de::value::StrDeserializer<'_, serde::de::value::Error> = name.into_deserializer();
    T::deserialize(de).ok()
}

/// Why a value has no variant name.
#[derive(Debug)]
struct NotUnitVariant;

impl std::fmt::Display for NotUnitVariant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("not a unit variant")
    }
}

impl std::error::Error for NotUnitVariant {}

impl serde::ser::Error for NotUnitVariant {
    fn custom<M: std::fmt::Display>(_: M) -> Self {
        NotUnitVariant
    }
}

/// A serializer that answers a unit variant's name and refuses everything else.
struct NameOf;

type No = Impossible<&'static str, NotUnitVariant>;

macro_rules! refuse {
    ($($method:ident($($arg:ty),*)),* $(,)?) => {$(
        fn $method(self, $(_: $arg),*) -> Result<&'static str, NotUnitVariant> {
            Err(NotUnitVariant)
        }
    )*};
}

impl Serializer for NameOf {
    type Ok = &'static str;
    type Error = NotUnitVariant;
    type SerializeSeq = No;
    type SerializeTuple = No;
    type SerializeTupleStruct = No;
    type SerializeTupleVariant = No;
    type SerializeMap = No;
    type SerializeStruct = No;
    type SerializeStructVariant = No;

    fn serialize_unit_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
    ) -> Result<&'static str, NotUnitVariant> {
        Ok(variant)
    }

    refuse!(
        serialize_bool(bool),
        serialize_i8(i8),
        serialize_i16(i16),
        serialize_i32(i32),
        serialize_i64(i64),
        serialize_u8(u8),
        serialize_u16(u16),
        serialize_u32(u32),
        serialize_u64(u64),
        serialize_f32(f32),
        serialize_f64(f64),
        serialize_char(char),
        serialize_str(&str),
        serialize_bytes(&[u8]),
        serialize_none(),
        serialize_unit(),
        serialize_unit_struct(&'static str),
    );

    fn serialize_some<V: ?Sized + Serialize>(self, _: &V) -> Result<&'static str, NotUnitVariant> {
        Err(NotUnitVariant)
    }
    fn serialize_newtype_struct<V: ?Sized + Serialize>(
        self,
        _: &'static str,
        _: &V,
    ) -> Result<&'static str, NotUnitVariant> {
        Err(NotUnitVariant)
    }
    fn serialize_newtype_variant<V: ?Sized + Serialize>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &V,
    ) -> Result<&'static str, NotUnitVariant> {
        Err(NotUnitVariant)
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<No, NotUnitVariant> {
        Err(NotUnitVariant)
    }
    fn serialize_tuple(self, _: usize) -> Result<No, NotUnitVariant> {
        Err(NotUnitVariant)
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<No, NotUnitVariant> {
        Err(NotUnitVariant)
    }
    fn serialize_tuple_variant(self, _: &'static str, _: u32, _: &'static str, _: usize) -> Result<No, NotUnitVariant> {
        Err(NotUnitVariant)
    }
    fn serialize_map(self, _: Option<usize>) -> Result<No, NotUnitVariant> {
        Err(NotUnitVariant)
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<No, NotUnitVariant> {
        Err(NotUnitVariant)
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<No, NotUnitVariant> {
        Err(NotUnitVariant)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Direction, ReportStatus, Verb};

    #[test]
    fn names_are_serdes_and_parse_back_to_the_variant() {
        for d in Direction::ALL {
            let name = variant_name(&d);
            assert_eq!(serde_json::to_value(d).unwrap(), serde_json::Value::from(name));
            assert_eq!(from_variant_name::<Direction>(name), Some(d));
        }
        assert_eq!(variant_name(&Verb::Deactivate), "deactivate");
        assert_eq!(variant_name(&ReportStatus::Failure), "failure");
        assert_eq!(from_variant_name::<Verb>("fly"), None);
    }

    #[test]
    #[should_panic(expected = "unit variants")]
    fn a_value_that_is_no_unit_variant_is_refused() {
        let _ = variant_name(&3u8);
    }
}
