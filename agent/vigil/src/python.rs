//! The Python semantics VIGIL's rules lean on, over JSON values as Python's `json` module decodes them: `float()`
//! (strings, booleans and numbers alike), `round()` (half to even), truthiness, and `str()`.

use serde_json::Value;

/// Python's `float(value)` of a decoded JSON value: a number, a boolean (an `int` in Python), or a string in
/// Python's float syntax (surrounding whitespace, a sign, `inf`, `infinity`, `nan` in any case, digits grouped by
/// single underscores); `None` where Python raises (`null`, objects, lists, other strings).
pub fn float(value: &Value) -> Option<f64> {
    match value {
        Value::Number(n) => n.as_f64(),
        Value::Bool(b) => Some(if *b { 1.0 } else { 0.0 }),
        Value::String(s) => float_of_str(s),
        Value::Null | Value::Array(_) | Value::Object(_) => None,
    }
}

/// Python's `float(text)`.
pub fn float_of_str(text: &str) -> Option<f64> {
    let t = text.trim();
    let unsigned = t.strip_prefix(['+', '-']).unwrap_or(t);
    match unsigned.to_ascii_lowercase().as_str() {
        "inf" | "infinity" | "nan" => return t.to_ascii_lowercase().parse().ok(),
        "" => return None,
        _ => {}
    }
    // Python allows an underscore only between two digits; Rust's parser allows none.
    let bytes = t.as_bytes();
    for (i, b) in bytes.iter().enumerate() {
        if *b == b'_' {
            let digit = |j: Option<usize>| j.and_then(|j| bytes.get(j)).is_some_and(u8::is_ascii_digit);
            if !digit(i.checked_sub(1)) || !digit(Some(i + 1)) {
                return None;
            }
        }
    }
    let plain: String = t.chars().filter(|c| *c != '_').collect();
    // Rust reads words Python does not ("infinity" handled above; no others) and nothing Python refuses.
    if !plain.bytes().all(|b| b.is_ascii_digit() || matches!(b, b'+' | b'-' | b'.' | b'e' | b'E')) {
        return None;
    }
    plain.parse().ok()
}

/// Python's `round(x)` to an integer: half to even; `None` where `int(round(x))` raises (NaN, infinities).
pub fn round_to_int(x: f64) -> Option<i64> {
    let r = x.round_ties_even();
    (r.is_finite() && r.abs() < 9.2e18).then_some(r as i64)
}

/// Python's `==` of two decoded JSON values: numbers by value, a boolean as the integer it is (`True == 1`),
/// lists and dicts item by item.
pub fn eq(a: &Value, b: &Value) -> bool {
    let number = |v: &Value| match v {
        Value::Number(n) => n.as_f64(),
        Value::Bool(b) => Some(if *b { 1.0 } else { 0.0 }),
        _ => None,
    };
    match (a, b) {
        (Value::Array(x), Value::Array(y)) => x.len() == y.len() && x.iter().zip(y).all(|(x, y)| eq(x, y)),
        (Value::Object(x), Value::Object(y)) => {
            x.len() == y.len() && x.iter().all(|(k, v)| y.get(k).is_some_and(|w| eq(v, w)))
        }
        _ => match (number(a), number(b)) {
            (Some(x), Some(y)) => x == y,
            _ => a == b,
        },
    }
}

/// Python's truthiness of a decoded JSON value.
pub fn truthy(value: &Value) -> bool {
    match value {
        Value::Null => false,
        Value::Bool(b) => *b,
        Value::Number(n) => n.as_f64().is_some_and(|f| f != 0.0),
        Value::String(s) => !s.is_empty(),
        Value::Array(a) => !a.is_empty(),
        Value::Object(o) => !o.is_empty(),
    }
}

/// Python's `str(value)` of a decoded JSON value (a string itself; numbers, booleans and `None` as Python prints
/// them; lists and dicts as their `repr`).
pub fn to_str(value: &Value) -> String {
    match value {
        Value::String(s) => s.clone(),
        other => repr(other),
    }
}

/// Python's `repr` of a decoded JSON value.
pub fn repr(value: &Value) -> String {
    match value {
        Value::Null => "None".into(),
        Value::Bool(true) => "True".into(),
        Value::Bool(false) => "False".into(),
        Value::Number(n) if n.is_i64() || n.is_u64() => n.to_string(),
        Value::Number(n) => float_repr(n.as_f64().unwrap_or(f64::NAN)),
        Value::String(s) => {
            let quote = if s.contains('\'') && !s.contains('"') { '"' } else { '\'' };
            let mut out = String::from(quote);
            for c in s.chars() {
                match c {
                    '\\' => out.push_str("\\\\"),
                    '\n' => out.push_str("\\n"),
                    '\r' => out.push_str("\\r"),
                    '\t' => out.push_str("\\t"),
                    c if c == quote => {
                        out.push('\\');
                        out.push(c);
                    }
                    c => out.push(c),
                }
            }
            out.push(quote);
            out
        }
        Value::Array(items) => format!("[{}]", items.iter().map(repr).collect::<Vec<_>>().join(", ")),
        Value::Object(map) => {
            let items: Vec<String> =
                map.iter().map(|(k, v)| format!("{}: {}", repr(&k.clone().into()), repr(v))).collect();
            format!("{{{}}}", items.join(", "))
        }
    }
}

/// Python's `repr(float)`: the shortest digits that read back, fixed notation for exponents from -4 to 15, else
/// `d.ddde+XX`; always with a decimal point or an exponent.
pub fn float_repr(x: f64) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    // Rust's `{:e}` gives the shortest round-trip digits: "1.5e-5", "1e16".
    let sci = format!("{x:e}");
    let (mantissa, exp) = sci.split_once('e').unwrap_or((&sci, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    if (-4..16).contains(&exp) {
        let fixed = format!("{x}");
        if fixed.contains('.') { fixed } else { format!("{fixed}.0") }
    } else {
        let sign = if exp < 0 { '-' } else { '+' };
        format!("{mantissa}e{sign}{:02}", exp.abs())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn float_reads_what_python_reads() {
        let cases = [
            (json!(3), Some(3.0)),
            (json!(2.5), Some(2.5)),
            (json!(true), Some(1.0)),
            (json!(" 4.5 "), Some(4.5)),
            (json!("1_000"), Some(1000.0)),
            (json!("-1e3"), Some(-1000.0)),
            (json!("Infinity"), Some(f64::INFINITY)),
            (json!("1__0"), None),
            (json!("_1"), None),
            (json!("0x10"), None),
            (json!("three"), None),
            (json!(""), None),
            (json!(null), None),
            (json!([1]), None),
        ];
        for (value, want) in cases {
            assert_eq!(float(&value), want, "{value}");
        }
        assert!(float(&json!("nan")).is_some_and(f64::is_nan));
    }

    #[test]
    fn round_is_half_to_even_and_str_prints_as_python_does() {
        assert_eq!([0.5, 1.5, 2.5, -0.5, 2.6].map(round_to_int), [Some(0), Some(2), Some(2), Some(0), Some(3)]);
        assert_eq!(round_to_int(f64::NAN), None);
        assert_eq!(to_str(&json!(5)), "5");
        assert_eq!(to_str(&json!(1.0)), "1.0");
        assert_eq!(to_str(&json!(1e16)), "1e+16");
        assert_eq!(to_str(&json!(0.0001)), "0.0001");
        assert_eq!(to_str(&json!(0.00001)), "1e-05");
        assert_eq!(to_str(&json!(true)), "True");
        assert_eq!(to_str(&json!(["a", null])), "['a', None]");
        assert_eq!(to_str(&json!({"k": "it's"})), "{'k': \"it's\"}");
        assert!(!truthy(&json!(0)) && !truthy(&json!("")) && truthy(&json!("0")) && !truthy(&json!({})));
        assert!(eq(&json!(true), &json!(1)) && eq(&json!(1), &json!(1.0)) && !eq(&json!("1"), &json!(1)));
        assert!(eq(&json!([false, {"a": 2}]), &json!([0, {"a": 2.0}])) && !eq(&json!(null), &json!(false)));
    }
}
