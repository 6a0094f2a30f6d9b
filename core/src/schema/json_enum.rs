//! Enum fields in the proto3 JSON mapping, read as their name or as any
//! number: proto3 keeps a value the schema does not name (a camera newer
//! than the schema, or a broken one), and its JSON writes such a value as
//! its number. The generated deserializers read every enum field through
//! [`EnumNumber`]; the serializers write the number when there is no name.

use std::marker::PhantomData;

use serde::{Deserialize, Deserializer};

/// An enum field's number, read from its name or from a number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnumNumber<T>(pub i32, PhantomData<T>);

/// What the JSON holds: a number, or what the enum reads (its name).
#[derive(Deserialize)]
#[serde(untagged)]
enum NumberOrName<T> {
    Number(i32),
    Name(T),
}

impl<'de, T: Deserialize<'de> + Into<i32>> Deserialize<'de> for EnumNumber<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(match NumberOrName::<T>::deserialize(d)? {
            NumberOrName::Number(n) => Self(n, PhantomData),
            NumberOrName::Name(v) => Self(v.into(), PhantomData),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schema::header::clip_metadata::ReadoutDirection;

    #[test]
    fn names_and_any_number_are_read() {
        let read =
            |text: &str| serde_json::from_str::<EnumNumber<ReadoutDirection>>(text).map(|e| e.0);
        assert_eq!(read("-2").unwrap(), -2);
        assert_eq!(read("7").unwrap(), 7);
        let named = serde_json::to_string(&ReadoutDirection::try_from(1).unwrap()).unwrap();
        assert_eq!(read(&named).unwrap(), 1);
        assert!(read("\"NO_SUCH_DIRECTION\"").is_err());
    }
}
