//! How well a metric predicts subjective scores, as the paper evaluates (section 5.3): PLCC after a logistic mapping, SROCC, KROCC, RMSE and Krasula et al.'s AUC_DS and AUC_BW, per fold and over folds, with the figures.
//!
//! Every number follows `python/train/tmqa_train/metrics.py` and `evaluate.py` (the agreement
//! test is `python/train/tests/test_evaluate_cli.py`); the command is `tmqa evaluate`
//! (`docs/evaluate.md`).

pub mod correlation;
pub mod data;
pub mod evaluate;
pub mod figures;
pub mod fit;
pub mod krasula;
pub mod measures;

pub use data::{Fold, MosTable, Scores};
pub use evaluate::{evaluate_all, join, Direction, FoldData, MetricResult};
pub use measures::{Measures, MEASURES};
