//! verify.png and the animated squeezes.
