//! The CarRacing environment (spec: ../shared/spec/car-racing-env.md).
pub mod consts;
pub mod geom;
pub mod raster;
pub mod track;
