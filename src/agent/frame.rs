//! What the CNN baseline sees: a car's rendered view cropped to the scene, the same when it
//! trains ([`crate::train::pixels`]) and when it drives ([`crate::agent::eval::Driver`]).

use crate::config::TrainError;
use crate::env::consts::{STATE_H, STATE_W};
use crate::env::raster::crop_scene;
use crate::env::{Env, EnvError};
use crate::nn::cnn::FRAME_LEN;

/// Renders a car's view and crops it to what the CNN sees, into buffers allocated once.
#[derive(Clone, Debug)]
pub struct PixelObserver {
    /// The full 96×96×3 observation.
    observation: Vec<u8>,
    /// Its 84×96×3 scene.
    frame: Vec<u8>,
}

impl Default for PixelObserver {
    fn default() -> Self {
        PixelObserver {
            observation: vec![0; STATE_H * STATE_W * 3],
            frame: vec![0; FRAME_LEN],
        }
    }
}

impl PixelObserver {
    /// Renders car `car` of `env` and returns its 84×96×3 frame.
    pub fn observe(&mut self, env: &Env, car: usize) -> Result<&[u8], TrainError> {
        env.observation(car, &mut self.observation)?;
        crop_scene(&self.observation, &mut self.frame).map_err(EnvError::Render)?;
        Ok(&self.frame)
    }

    /// The frame of the last [`PixelObserver::observe`].
    pub fn frame(&self) -> &[u8] {
        &self.frame
    }
}
