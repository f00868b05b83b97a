//! Distortions of a textured mesh as in the paper's dataset (SPEC section 1).
