//! (placeholder, filled by its issue)
pub mod cnn;
pub mod conv;
