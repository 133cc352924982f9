//! Number lists as XML attribute values.

use std::fmt::{self, Display, Formatter};

/// Space-separated numbers, each in Rust's shortest round-trip form, so that a parser
/// reads back exactly the table's `f64` values (the URDF and MJCF must agree to 1e-9).
#[derive(Debug, Clone, Copy)]
pub struct Numbers<'a>(pub &'a [f64]);

impl Display for Numbers<'_> {
    fn fmt(&self, f: &mut Formatter<'_>) -> fmt::Result {
        for (i, value) in self.0.iter().enumerate() {
            if i > 0 {
                f.write_str(" ")?;
            }
            write!(f, "{value}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::Numbers;

    #[test]
    fn numbers_round_trip_exactly() {
        let values = [0.0, -2.9670597283903604, 0.1 + 0.2, 1e-12];
        let text = Numbers(&values).to_string();
        let parsed: Vec<f64> = text.split(' ').map(|s| s.parse().unwrap()).collect();
        assert_eq!(parsed, values);
        assert_eq!(Numbers(&[0.0, 1.5]).to_string(), "0 1.5");
    }
}
