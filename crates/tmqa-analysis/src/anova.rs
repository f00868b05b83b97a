//! The paper's ANOVA (section 6.1: LoD x qp x qt x T_Q x T_S on the quality): the main
//! effects of the five parameters and their ten two-way interactions, optionally with the
//! source model as a further main effect, fitted by least squares on a treatment-coded
//! design.
//!
//! Sums of squares are of **Type II**: a term's sum of squares is what it adds to the model
//! made of every term that does not contain it (a main effect is tested after the other main
//! effects and the interactions it is not part of; an interaction after everything else).
//! The paper's MOS table is unbalanced (its 3000 stimuli were chosen, not the grid), so Type I
//! would depend on the order of the terms; Type III tests a main effect with its own
//! interactions in the model, which depends on the coding and breaks marginality. Type II is
//! invariant to the coding and is the most powerful test of main effects when interactions
//! are small, which is what a ranking of the parameters asks. It is statsmodels'
//! `anova_lm(ols(...).fit(), typ=2)`, against which this is checked
//! (`bench/analyze_vs_statsmodels.py`, `tests/golden/`).

use crate::data::Observations;
use crate::linalg::Gram;
use crate::special::f_survival;

/// One term of the model: the factors it crosses (0..5 the parameters, 5 the source).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Term {
    pub factors: Vec<usize>,
}

/// A factor index for the source model.
pub const SOURCE: usize = 5;

/// One line of the ANOVA table.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Effect {
    /// `lod`, `qp:qt`, `source`, ...
    pub term: String,
    pub df: usize,
    pub sum_sq: f64,
    pub mean_sq: f64,
    pub f: f64,
    pub p: f64,
    /// SS_effect / (SS_effect + SS_residual).
    pub partial_eta_sq: f64,
}

/// The ANOVA table.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Anova {
    pub sum_of_squares_type: &'static str,
    pub n: usize,
    pub effects: Vec<Effect>,
    pub residual_df: usize,
    pub residual_sum_sq: f64,
    /// The parameters of the fitted model (its rank).
    pub rank: usize,
    pub r_squared: f64,
    pub source_factor: bool,
}

/// The terms: the five main effects, (the source,) then the ten pairs in the paper's order.
pub fn terms(source_factor: bool) -> Vec<Term> {
    let mut terms: Vec<Term> = (0..5).map(|f| Term { factors: vec![f] }).collect();
    if source_factor {
        terms.push(Term {
            factors: vec![SOURCE],
        });
    }
    for a in 0..5 {
        for b in (a + 1)..5 {
            terms.push(Term {
                factors: vec![a, b],
            });
        }
    }
    terms
}

impl Term {
    pub fn name(&self, obs: &Observations) -> String {
        self.factors
            .iter()
            .map(|&f| factor_name(obs, f))
            .collect::<Vec<_>>()
            .join(":")
    }

    /// Whether `other` strictly contains this term (a higher-order term it is marginal to).
    fn within(&self, other: &Term) -> bool {
        other.factors.len() > self.factors.len()
            && self.factors.iter().all(|f| other.factors.contains(f))
    }
}

pub fn factor_name(obs: &Observations, factor: usize) -> String {
    if factor == SOURCE {
        "source".to_owned()
    } else {
        obs.factors[factor].name.to_owned()
    }
}

fn level_count(obs: &Observations, factor: usize) -> usize {
    if factor == SOURCE {
        obs.sources.len()
    } else {
        obs.factors[factor].levels.len()
    }
}

/// The design's columns: the intercept, then a block per term of the products of its
/// factors' indicator columns, each factor's first level being the reference.
struct Design {
    terms: Vec<Term>,
    starts: Vec<usize>,
    /// Levels minus one, per factor (0..5, SOURCE).
    radix: [usize; 6],
    p: usize,
}

impl Design {
    fn new(obs: &Observations, terms: Vec<Term>) -> Design {
        let mut radix = [0; 6];
        for (f, r) in radix.iter_mut().enumerate() {
            *r = level_count(obs, f).saturating_sub(1);
        }
        let mut starts = Vec::with_capacity(terms.len());
        let mut p = 1;
        for term in &terms {
            starts.push(p);
            p += term.factors.iter().map(|&f| radix[f]).product::<usize>();
        }
        Design {
            terms,
            starts,
            radix,
            p,
        }
    }

    fn columns(&self, term: usize) -> std::ops::Range<usize> {
        let end = self.starts.get(term + 1).copied().unwrap_or(self.p);
        self.starts[term]..end
    }

    /// The columns that are 1 for a row with these factor levels (the others are 0).
    fn active(&self, levels: &[usize; 6], out: &mut Vec<(usize, f64)>) {
        out.clear();
        out.push((0, 1.0));
        for (t, term) in self.terms.iter().enumerate() {
            let mut offset = 0;
            let mut on = true;
            for &f in &term.factors {
                if levels[f] == 0 {
                    on = false;
                    break;
                }
                offset = offset * self.radix[f] + (levels[f] - 1);
            }
            if on {
                out.push((self.starts[t] + offset, 1.0));
            }
        }
    }
}

/// The Type II ANOVA of the observations' quality.
pub fn anova(obs: &Observations, source_factor: bool) -> Anova {
    let design = Design::new(obs, terms(source_factor));
    // Centring y keeps y'y (the total sum of squares) from dwarfing the residual.
    let mean = obs.rows.iter().map(|r| r.quality).sum::<f64>() / obs.rows.len() as f64;
    let mut gram = Gram::new(design.p);
    let mut active = Vec::with_capacity(design.terms.len() + 1);
    for row in &obs.rows {
        let mut levels = [0usize; 6];
        for (slot, &l) in levels.iter_mut().zip(&row.levels) {
            *slot = l as usize;
        }
        levels[SOURCE] = row.source as usize;
        design.active(&levels, &mut active);
        gram.add(&active, row.quality - mean);
    }
    let (residual_sum_sq, rank) = gram.residual();
    let residual_df = obs.rows.len().saturating_sub(rank);
    let residual_ms = residual_sum_sq / residual_df as f64;
    let effects = design
        .terms
        .iter()
        .enumerate()
        .map(|(t, term)| {
            // The model of every term not containing this one, without it ...
            let base: Vec<usize> = std::iter::once(0)
                .chain(
                    design
                        .terms
                        .iter()
                        .enumerate()
                        .filter(|(u, other)| *u != t && !term.within(other))
                        .flat_map(|(u, _)| design.columns(u)),
                )
                .collect();
            // ... and what adding it explains.
            let added: Vec<usize> = design.columns(t).collect();
            let (sum_sq, df) = gram.extra_ss(&base, &added);
            let mean_sq = sum_sq / df as f64;
            let f = mean_sq / residual_ms;
            Effect {
                term: term.name(obs),
                df,
                sum_sq,
                mean_sq,
                f,
                p: f_survival(f, df as f64, residual_df as f64),
                partial_eta_sq: sum_sq / (sum_sq + residual_sum_sq),
            }
        })
        .collect();
    Anova {
        sum_of_squares_type: "II",
        n: obs.rows.len(),
        effects,
        residual_df,
        residual_sum_sq,
        rank,
        r_squared: 1.0 - residual_sum_sq / gram.yy,
        source_factor,
    }
}
