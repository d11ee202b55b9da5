//! Checks JSON text before it is read into the engine's types: a key given twice in one
//! object is an error (a JSON reader would keep the last one silently), and nesting is
//! bounded.

use std::collections::HashSet;
use std::fmt;

use serde::de::{self, DeserializeSeed, Deserializer, MapAccess, SeqAccess, Visitor};

/// Deepest nesting of arrays and objects accepted (the scene formats nest a few levels).
pub const MAX_DEPTH: usize = 64;

/// Checks that no object of the JSON text `text` names a key twice and that it nests no
/// deeper than [`MAX_DEPTH`]. The error names the key with its line and column.
pub fn check(text: &str) -> Result<(), serde_json::Error> {
    let mut d = serde_json::Deserializer::from_str(text);
    Walk { depth: 0 }.deserialize(&mut d)?;
    d.end()
}

struct Walk {
    depth: usize,
}

impl<'de> DeserializeSeed<'de> for Walk {
    type Value = ();

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for Walk {
    type Value = ();

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("JSON")
    }

    fn visit_bool<E>(self, _: bool) -> Result<(), E> {
        Ok(())
    }

    fn visit_i64<E>(self, _: i64) -> Result<(), E> {
        Ok(())
    }

    fn visit_u64<E>(self, _: u64) -> Result<(), E> {
        Ok(())
    }

    fn visit_f64<E>(self, _: f64) -> Result<(), E> {
        Ok(())
    }

    fn visit_str<E>(self, _: &str) -> Result<(), E> {
        Ok(())
    }

    fn visit_unit<E>(self) -> Result<(), E> {
        Ok(())
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        let depth = self.depth + 1;
        if depth > MAX_DEPTH {
            return Err(de::Error::custom(format!(
                "nested deeper than {MAX_DEPTH} levels"
            )));
        }
        while seq.next_element_seed(Walk { depth })?.is_some() {}
        Ok(())
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        let depth = self.depth + 1;
        if depth > MAX_DEPTH {
            return Err(de::Error::custom(format!(
                "nested deeper than {MAX_DEPTH} levels"
            )));
        }
        let mut keys = HashSet::new();
        while let Some(key) = map.next_key::<String>()? {
            if !keys.insert(key.clone()) {
                return Err(de::Error::custom(format!("duplicate key \"{key}\"")));
            }
            map.next_value_seed(Walk { depth })?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn duplicate_keys_are_errors_at_any_depth() {
        assert!(check(r#"{"a": 1, "b": [1, {"c": 2}], "d": null}"#).is_ok());
        let e = check(r#"{"a": 1, "a": 2}"#).unwrap_err().to_string();
        assert!(
            e.contains("duplicate key \"a\"") && e.contains("line 1"),
            "{e}"
        );
        let e = check("{\"x\": [{\"k\": 1,\n \"k\": 2}]}")
            .unwrap_err()
            .to_string();
        assert!(e.contains("\"k\"") && e.contains("line 2"), "{e}");
        // The same key in two objects is fine.
        assert!(check(r#"[{"k": 1}, {"k": 2}]"#).is_ok());
    }

    #[test]
    fn deep_nesting_and_trailing_text_are_errors() {
        let deep = "[".repeat(MAX_DEPTH + 1) + &"]".repeat(MAX_DEPTH + 1);
        assert!(check(&deep).is_err());
        let ok = "[".repeat(MAX_DEPTH) + &"]".repeat(MAX_DEPTH);
        assert!(check(&ok).is_ok());
        assert!(check("{} x").is_err());
        assert!(check("").is_err());
    }
}
