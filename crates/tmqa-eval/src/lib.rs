//! How well a metric predicts subjective scores, as the paper evaluates (section 5.3): PLCC after a logistic mapping, SROCC, KROCC, RMSE and Krasula et al.'s AUC_DS and AUC_BW, per fold and over folds, with the figures.

pub mod correlation;
