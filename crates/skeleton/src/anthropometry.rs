//! The anthropometric spec a model is built from, and the percentile presets.

use serde::{Deserialize, Serialize};

use crate::error::SkeletonError;

/// Sex of the anthropometric spec (selects the de Leva 1996 segment table).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Sex {
    /// Female tables.
    Female,
    /// Male tables.
    Male,
}

impl std::str::FromStr for Sex {
    type Err = SkeletonError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "f" | "female" => Ok(Sex::Female),
            "m" | "male" => Ok(Sex::Male),
            _ => Err(SkeletonError::InvalidSex(s.to_owned())),
        }
    }
}

/// The body a model is built for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Anthropometry {
    /// Standing height (m), 1.0 to 2.5.
    pub stature_m: f64,
    /// Body mass (kg), 20 to 300.
    pub mass_kg: f64,
    /// Sex.
    pub sex: Sex,
    /// Hand length HL: wrist crease to the tip of digit III (m), 0.08 to 0.35 (ANSUR II
    /// `handlength`).
    pub hand_length_m: f64,
    /// Hand breadth HB: metacarpale II to V (m), 0.04 to 0.15 (ANSUR II `handbreadth`).
    pub hand_breadth_m: f64,
}

/// The six percentile presets, 5th female to 95th male.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Preset {
    /// 5th-percentile female.
    P5F,
    /// 50th-percentile female.
    P50F,
    /// 95th-percentile female.
    P95F,
    /// 5th-percentile male.
    P5M,
    /// 50th-percentile male.
    P50M,
    /// 95th-percentile male.
    P95M,
}

impl Preset {
    /// All presets, smallest to largest.
    pub const ALL: [Preset; 6] = [
        Preset::P5F,
        Preset::P50F,
        Preset::P95F,
        Preset::P5M,
        Preset::P50M,
        Preset::P95M,
    ];

    /// The preset's name, e.g. `P50M`.
    pub fn name(self) -> &'static str {
        match self {
            Preset::P5F => "P5F",
            Preset::P50F => "P50F",
            Preset::P95F => "P95F",
            Preset::P5M => "P5M",
            Preset::P50M => "P50M",
            Preset::P95M => "P95M",
        }
    }

    /// Parses a preset name (case-insensitive).
    pub fn from_name(name: &str) -> Result<Preset, SkeletonError> {
        Preset::ALL
            .into_iter()
            .find(|p| p.name().eq_ignore_ascii_case(name))
            .ok_or_else(|| SkeletonError::UnknownPreset(name.to_owned()))
    }

    /// The preset's anthropometry.
    ///
    /// Percentiles of ANSUR II (2012 U.S. Army Anthropometric Survey, public working databases,
    /// n = 4082 men, 1986 women), computed unweighted from the raw records
    /// (`data/ansur2_summary_computed.csv`, rows `stature`, `weightkg`, `handlength`,
    /// `handbreadth`, columns p05/p50/p95). Each preset takes every measure at the same
    /// percentile.
    pub fn anthropometry(self) -> Anthropometry {
        // (stature mm, mass kg, hand length mm, hand breadth mm)
        let (s, m, hl, hb, sex) = match self {
            Preset::P5F => (1525.0, 51.3, 165.0, 72.0, Sex::Female),
            Preset::P50F => (1626.0, 66.8, 180.0, 78.0, Sex::Female),
            Preset::P95F => (1740.0, 87.1, 199.0, 85.0, Sex::Female),
            Preset::P5M => (1648.0, 64.4, 177.0, 81.0, Sex::Male),
            Preset::P50M => (1755.0, 84.6, 193.0, 88.0, Sex::Male),
            Preset::P95M => (1870.0, 110.7, 210.0, 96.0, Sex::Male),
        };
        Anthropometry {
            stature_m: s / 1000.0,
            mass_kg: m,
            sex,
            hand_length_m: hl / 1000.0,
            hand_breadth_m: hb / 1000.0,
        }
    }
}

impl Anthropometry {
    /// A custom body: the hand is scaled from the 50th-percentile hand of the same sex by the
    /// stature ratio.
    pub fn custom(stature_m: f64, mass_kg: f64, sex: Sex) -> Result<Anthropometry, SkeletonError> {
        let reference = match sex {
            Sex::Female => Preset::P50F,
            Sex::Male => Preset::P50M,
        }
        .anthropometry();
        let k = stature_m / reference.stature_m;
        let a = Anthropometry {
            stature_m,
            mass_kg,
            sex,
            hand_length_m: reference.hand_length_m * k,
            hand_breadth_m: reference.hand_breadth_m * k,
        };
        a.validate()?;
        Ok(a)
    }

    /// Checks every field is finite and within the range the model is built for.
    pub fn validate(&self) -> Result<(), SkeletonError> {
        let check = |field: &'static str, value: f64, lo: f64, hi: f64| {
            if !value.is_finite() {
                Err(SkeletonError::InvalidAnthropometry {
                    field,
                    value,
                    reason: "not a finite number",
                })
            } else if value <= 0.0 {
                Err(SkeletonError::InvalidAnthropometry {
                    field,
                    value,
                    reason: "must be positive",
                })
            } else if value < lo || value > hi {
                Err(SkeletonError::InvalidAnthropometry {
                    field,
                    value,
                    reason: "outside the supported human range",
                })
            } else {
                Ok(())
            }
        };
        check("stature_m", self.stature_m, 1.0, 2.5)?;
        check("mass_kg", self.mass_kg, 20.0, 300.0)?;
        check("hand_length_m", self.hand_length_m, 0.08, 0.35)?;
        check("hand_breadth_m", self.hand_breadth_m, 0.04, 0.15)?;
        Ok(())
    }
}
