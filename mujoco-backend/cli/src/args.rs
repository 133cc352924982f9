//! Command-line values shared by several subcommands.

use std::path::PathBuf;

use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use gpdmp_sim::artefacts::{self, GPDMP_FMU};

/// The learner FMU to run.
#[derive(Args, Debug, Clone)]
pub struct LearnerFmu {
    /// The packaged learner [default: fmu/GpDmp.fmu in the `target` folder the gpdmp
    /// executable runs from].
    #[arg(long)]
    pub fmu: Option<PathBuf>,
}

impl LearnerFmu {
    /// The FMU's path, which exists.
    pub fn path(&self) -> Result<PathBuf> {
        artefacts::fmu_path(self.fmu.clone(), GPDMP_FMU).context("the learner FMU")
    }
}

/// `name=value`, both trimmed.
pub fn parse_param(s: &str) -> Result<(String, String)> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| anyhow!("`{s}` is not name=value"))?;
    Ok((name.trim().to_owned(), value.trim().to_owned()))
}

/// A length in metres: finite and not negative.
pub fn parse_length(s: &str) -> Result<f64> {
    let value: f64 = s
        .trim()
        .parse()
        .with_context(|| format!("`{s}` is not a number"))?;
    if !(value.is_finite() && value >= 0.0) {
        bail!("`{s}` is not a length of at least 0 m");
    }
    Ok(value)
}

/// `WIDTHxHEIGHT` in pixels.
pub fn parse_size(s: &str) -> Result<(u32, u32)> {
    let (w, h) = s
        .split_once('x')
        .ok_or_else(|| anyhow!("`{s}` is not WIDTHxHEIGHT"))?;
    let parse = |v: &str| v.parse::<u32>().with_context(|| format!("`{v}`"));
    Ok((parse(w)?, parse(h)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_and_sizes_parse() {
        assert_eq!(
            parse_param("u_trig = 0.1").unwrap(),
            ("u_trig".into(), "0.1".into())
        );
        assert!(parse_param("u_trig").is_err());
        assert_eq!(parse_size("640x480").unwrap(), (640, 480));
        assert!(parse_size("640").is_err());
        assert!(parse_size("640xabc").is_err());
    }

    #[test]
    fn lengths_are_finite_and_not_negative() {
        assert_eq!(parse_length(" 0.025").unwrap(), 0.025);
        assert_eq!(parse_length("0").unwrap(), 0.0);
        for bad in ["-0.01", "inf", "NaN", "2 cm"] {
            assert!(parse_length(bad).is_err(), "{bad}");
        }
    }
}
