//! Distortion parameters, each a type that only holds valid values, and stimulus names.

use std::fmt;
use std::str::FromStr;

use tmqa_conditions::distortions::{
    GRID_LOD, GRID_QP, GRID_QT, GRID_TQ, GRID_TS, JPEG_QUALITY, LEVELS_OF_DETAIL,
    QUANTIZATION_BITS, TEXTURE_SIZE,
};

use crate::DistortError;

macro_rules! bounded_parameter {
    ($(#[$doc:meta])* $name:ident($repr:ty), $label:literal, $range:expr, $allowed:literal) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub struct $name($repr);

        impl $name {
            pub fn new(value: $repr) -> Result<Self, DistortError> {
                if $range.contains(&value) {
                    Ok($name(value))
                } else {
                    Err(DistortError::InvalidParameter { name: $label, value: value.to_string(), allowed: $allowed })
                }
            }

            pub fn get(self) -> $repr {
                self.0
            }
        }

        impl FromStr for $name {
            type Err = DistortError;
            fn from_str(s: &str) -> Result<Self, DistortError> {
                let value = s.trim().parse::<$repr>().map_err(|_| DistortError::InvalidParameter {
                    name: $label,
                    value: format!("'{s}'"),
                    allowed: $allowed,
                })?;
                $name::new(value)
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                self.0.fmt(f)
            }
        }
    };
}

bounded_parameter!(
    /// A simplification level `L1..L10` (paper section 3.3: faces F0 - k (F0 - 2000) / 10).
    LevelOfDetail(u8), "level of detail", LEVELS_OF_DETAIL, "must be 1 to 10"
);
bounded_parameter!(
    /// Quantization bits of an attribute, within what Draco accepts.
    QuantizationBits(u32), "quantization", QUANTIZATION_BITS, "must be 1 to 30 bits (Draco's limit)"
);
bounded_parameter!(
    /// The side of the square resampled texture, in pixels.
    TextureSize(u32), "texture size", TEXTURE_SIZE, "must be 1 to 16384 pixels"
);
bounded_parameter!(
    /// JPEG quality on libjpeg's 1..100 scale.
    JpegQuality(u8), "JPEG quality", JPEG_QUALITY, "must be 1 to 100"
);

/// One point of the distortion space; `None` leaves that kind of distortion out.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Distortion {
    pub lod: Option<LevelOfDetail>,
    pub qp: Option<QuantizationBits>,
    pub qt: Option<QuantizationBits>,
    pub ts: Option<TextureSize>,
    pub tq: Option<JpegQuality>,
}

/// A model name becomes a file name and a manifest field: it must be a plain file name (not
/// empty, not hidden, no path separator) without the CSV's commas or quotes.
pub fn check_model_name(name: &str) -> Result<(), &'static str> {
    let bad = name.is_empty()
        || name.starts_with('.')
        || name.contains(['/', '\\', ',', '"', '\n', '\r', '\0']);
    if bad {
        Err("must be a plain file name (not empty, not starting with '.', no '/') without commas or quotes")
    } else {
        Ok(())
    }
}

impl Distortion {
    /// The mesh part of the authors' names: `<model>_simpL<k>_qp<qp>_qt<qt>`, without the
    /// parts that are left out.
    pub fn mesh_name(&self, model: &str) -> String {
        let mut name = model.to_string();
        if let Some(k) = self.lod {
            name += &format!("_simpL{k}");
        }
        if let Some(qp) = self.qp {
            name += &format!("_qp{qp}");
        }
        if let Some(qt) = self.qt {
            name += &format!("_qt{qt}");
        }
        name
    }

    /// The authors' stimulus name, `<model>_simpL<k>_qp<qp>_qt<qt>_decompJPEG_<TS>x<TS>_Q<TQ>`
    /// (paper section 3.3), without the parts that are left out.
    pub fn stimulus_name(&self, model: &str) -> String {
        let mut name = self.mesh_name(model);
        if self.ts.is_some() || self.tq.is_some() {
            name += "_decompJPEG";
        }
        if let Some(ts) = self.ts {
            name += &format!("_{ts}x{ts}");
        }
        if let Some(tq) = self.tq {
            name += &format!("_Q{tq}");
        }
        name
    }
}

/// The levels of each parameter in a grid of stimuli.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GridLevels {
    pub lods: Vec<LevelOfDetail>,
    pub qps: Vec<QuantizationBits>,
    pub qts: Vec<QuantizationBits>,
    pub sizes: Vec<TextureSize>,
    pub qualities: Vec<JpegQuality>,
}

impl GridLevels {
    /// The paper's levels (paper section 3.3): 10 x 5 x 5 x 5 x 5 = 6250 stimuli per source.
    pub fn paper() -> Self {
        GridLevels {
            lods: GRID_LOD.map(LevelOfDetail).to_vec(),
            qps: GRID_QP.map(QuantizationBits).to_vec(),
            qts: GRID_QT.map(QuantizationBits).to_vec(),
            sizes: GRID_TS.map(TextureSize).to_vec(),
            qualities: GRID_TQ.map(JpegQuality).to_vec(),
        }
    }

    /// The number of stimuli per source.
    pub fn len(&self) -> usize {
        self.lods.len() * self.qps.len() * self.qts.len() * self.sizes.len() * self.qualities.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The same grid with each level given once (`--lod 1,1` is `--lod 1`), in the order
    /// first given: a repeated level would name the same stimulus twice.
    pub fn without_repeats(&self) -> GridLevels {
        fn first_of_each<T: PartialEq + Copy>(levels: &[T]) -> Vec<T> {
            let mut kept = Vec::new();
            for &level in levels {
                if !kept.contains(&level) {
                    kept.push(level);
                }
            }
            kept
        }
        GridLevels {
            lods: first_of_each(&self.lods),
            qps: first_of_each(&self.qps),
            qts: first_of_each(&self.qts),
            sizes: first_of_each(&self.sizes),
            qualities: first_of_each(&self.qualities),
        }
    }
}
