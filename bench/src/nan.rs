//! JSON has no NaN: serde_json writes non-finite floats as `null`. These read
//! `null` back as NaN, so a flight record survives the trip between the
//! plant process and `tunnel fly`.

use serde::{Deserialize, Deserializer};

/// An `f64` field that may have been written as `null`.
pub fn f64_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// An `f32` field that may have been written as `null`.
pub fn f32_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<f32, D::Error> {
    Ok(Option::<f32>::deserialize(d)?.unwrap_or(f32::NAN))
}

/// An `[f32; 4]` field whose elements may have been written as `null`.
pub fn f32x4_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<[f32; 4], D::Error> {
    Ok(<[Option<f32>; 4]>::deserialize(d)?.map(|v| v.unwrap_or(f32::NAN)))
}

#[cfg(test)]
mod tests {
    #[derive(serde::Serialize, serde::Deserialize)]
    struct T {
        #[serde(deserialize_with = "super::f64_or_nan")]
        a: f64,
        #[serde(deserialize_with = "super::f32_or_nan")]
        b: f32,
    }

    #[test]
    fn non_finite_values_round_trip_as_nan() {
        let json = serde_json::to_string(&T {
            a: f64::NAN,
            b: f32::INFINITY,
        })
        .unwrap();
        assert_eq!(json, r#"{"a":null,"b":null}"#);
        let t: T = serde_json::from_str(&json).unwrap();
        assert!(t.a.is_nan() && t.b.is_nan());
        let t: T = serde_json::from_str(r#"{"a":1.5,"b":2.0}"#).unwrap();
        assert_eq!((t.a, t.b), (1.5, 2.0));
    }
}
