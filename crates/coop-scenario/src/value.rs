//! [`ScenarioValue`]: the value of one scenario key as a TOML file writes it (an override's, a
//! sweep key's), so that no other crate handles TOML's own types.

use std::fmt;

/// A value of a scenario key, typed as in a TOML file: a boolean, an integer, a float, a string,
/// an array or a table of such values. Its [`Display`](fmt::Display) is its TOML text
/// (`20`, `5.0`, `"text"`, `[0.0, 0.1]`).
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioValue(pub(crate) toml::Value);

impl ScenarioValue {
    /// `true` or `false`.
    pub fn boolean(b: bool) -> ScenarioValue {
        ScenarioValue(toml::Value::Boolean(b))
    }

    /// An integer.
    pub fn integer(i: i64) -> ScenarioValue {
        ScenarioValue(toml::Value::Integer(i))
    }

    /// A float.
    pub fn float(x: f64) -> ScenarioValue {
        ScenarioValue(toml::Value::Float(x))
    }

    /// A string.
    pub fn string(s: impl Into<String>) -> ScenarioValue {
        ScenarioValue(toml::Value::String(s.into()))
    }

    /// An array of values.
    pub fn array(items: impl IntoIterator<Item = ScenarioValue>) -> ScenarioValue {
        ScenarioValue(toml::Value::Array(items.into_iter().map(|v| v.0).collect()))
    }

    /// An array of floats.
    pub fn floats(items: impl IntoIterator<Item = f64>) -> ScenarioValue {
        ScenarioValue(toml::Value::Array(
            items.into_iter().map(toml::Value::Float).collect(),
        ))
    }

    /// A table (an inline table in a file: `{ left = 1.1 }`); a repeated key keeps its last value.
    pub fn table(entries: impl IntoIterator<Item = (String, ScenarioValue)>) -> ScenarioValue {
        ScenarioValue(toml::Value::Table(
            entries.into_iter().map(|(k, v)| (k, v.0)).collect(),
        ))
    }

    /// The integer, if it is one.
    pub fn as_integer(&self) -> Option<i64> {
        self.0.as_integer()
    }

    /// The float, if it is one (not an integer).
    pub fn as_float(&self) -> Option<f64> {
        self.0.as_float()
    }

    /// The number, if it is a float or an integer.
    pub fn as_f64(&self) -> Option<f64> {
        match self.0 {
            toml::Value::Float(f) => Some(f),
            toml::Value::Integer(i) => Some(i as f64),
            _ => None,
        }
    }

    /// The string, if it is one.
    pub fn as_str(&self) -> Option<&str> {
        self.0.as_str()
    }

    /// The items, if it is an array.
    pub fn items(&self) -> Option<Vec<ScenarioValue>> {
        self.0
            .as_array()
            .map(|a| a.iter().cloned().map(ScenarioValue).collect())
    }

    /// The name of its type as TOML calls it (`integer`, `float`, `string`, `array`, `table`, …).
    pub fn type_name(&self) -> &'static str {
        self.0.type_str()
    }

    /// The value as a cell of a results table: a string as itself (no quotes), a number or a
    /// boolean as its text, an array as `[a, b]` of its items' cells.
    pub fn cell(&self) -> String {
        fn cell(v: &toml::Value) -> String {
            match v {
                toml::Value::String(s) => s.clone(),
                toml::Value::Float(f) => format!("{f}"),
                toml::Value::Integer(i) => i.to_string(),
                toml::Value::Boolean(b) => b.to_string(),
                toml::Value::Array(a) => {
                    format!("[{}]", a.iter().map(cell).collect::<Vec<_>>().join(", "))
                }
                other => other.to_string(),
            }
        }
        cell(&self.0)
    }
}

/// Serialises as the value itself (a number, a string, a list, a map), as its TOML form would.
impl serde::Serialize for ScenarioValue {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.0.serialize(s)
    }
}

impl fmt::Display for ScenarioValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_print_as_toml_and_as_cells() {
        let v = ScenarioValue::array([
            ScenarioValue::float(0.5),
            ScenarioValue::integer(2),
            ScenarioValue::string("a b"),
        ]);
        assert_eq!(v.to_string(), r#"[0.5, 2, "a b"]"#);
        assert_eq!(v.cell(), "[0.5, 2, a b]");
        assert_eq!(ScenarioValue::float(1.0).cell(), "1");
        assert_eq!(ScenarioValue::float(1.0).to_string(), "1.0");
        assert_eq!(ScenarioValue::integer(3).as_f64(), Some(3.0));
        assert_eq!(ScenarioValue::string("x").as_f64(), None);
        assert_eq!(v.items().map(|i| i.len()), Some(3));
        let t = ScenarioValue::table([("left".to_string(), ScenarioValue::boolean(true))]);
        assert_eq!(t.type_name(), "table");
        assert_eq!(t.to_string(), "{ left = true }");
    }
}
