//! Exploration noise 𝒩 of Algorithm 1: the Ornstein–Uhlenbeck process Lillicrap et al. used
//! (θ = 0.15, σ = 0.2, dt = 1), with an optional per-episode decay of σ ("exponentially
//! decaying OU noise", §II), and plain Gaussian noise as used by TD3.

use crate::json::{FromJson, ToJson};
use crate::rng::Rng;

/// Parameters of the Ornstein–Uhlenbeck process.
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(deny_unknown_fields)]
pub struct OuConfig {
    /// Mean-reversion rate θ.
    pub theta: f64,
    /// Volatility σ at the first episode.
    pub sigma: f64,
    /// Time step dt.
    pub dt: f64,
    /// σ is multiplied by this after every episode (1.0 = no decay).
    pub sigma_decay_per_episode: f64,
}

impl Default for OuConfig {
    fn default() -> Self {
        OuConfig {
            theta: 0.15,
            sigma: 0.2,
            dt: 1.0,
            sigma_decay_per_episode: 1.0,
        }
    }
}

/// Temporally correlated noise `x ← x + θ(0 − x)dt + σ√dt·N(0,1)`, one process per action
/// dimension, restarted at zero every episode.
#[derive(Clone, Debug)]
pub struct OrnsteinUhlenbeck {
    cfg: OuConfig,
    sigma: f64,
    x: Vec<f64>,
}

impl OrnsteinUhlenbeck {
    /// A process for `dim` action dimensions, starting at zero.
    pub fn new(cfg: OuConfig, dim: usize) -> Self {
        OrnsteinUhlenbeck {
            sigma: cfg.sigma,
            cfg,
            x: vec![0.0; dim],
        }
    }

    /// The current σ (after any decay).
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// Advances the process one step and writes it into `out` (length = dim; extra entries of
    /// `out` are left alone).
    pub fn sample(&mut self, rng: &mut Rng, out: &mut [f32]) {
        let (theta, dt) = (self.cfg.theta, self.cfg.dt);
        let scale = self.sigma * dt.sqrt();
        for (x, o) in self.x.iter_mut().zip(out.iter_mut()) {
            *x += -theta * *x * dt + scale * rng.normal();
            *o = *x as f32;
        }
    }

    /// Restarts the process at zero for a new episode, without decaying σ.
    pub fn reset(&mut self) {
        self.x.fill(0.0);
    }

    /// Ends an episode: restarts at zero and applies the per-episode σ decay.
    pub fn end_episode(&mut self) {
        self.reset();
        self.sigma *= self.cfg.sigma_decay_per_episode;
    }
}

/// Independent N(0, σ²) noise per action dimension.
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
pub struct Gaussian {
    /// Standard deviation σ.
    pub sigma: f64,
}

impl Gaussian {
    /// Writes one fresh draw per entry of `out`.
    pub fn sample(&self, rng: &mut Rng, out: &mut [f32]) {
        for o in out.iter_mut() {
            *o = (self.sigma * rng.normal()) as f32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ou_is_mean_reverting_with_the_stationary_spread() {
        let mut ou = OrnsteinUhlenbeck::new(OuConfig::default(), 1);
        let mut rng = Rng::new(4);
        let mut out = [0.0f32];
        let (mut sum, mut sq, mut lag, mut prev) = (0.0, 0.0, 0.0, 0.0);
        let n = 200_000;
        for _ in 0..n {
            ou.sample(&mut rng, &mut out);
            let v = out[0] as f64;
            sum += v;
            sq += v * v;
            lag += v * prev;
            prev = v;
        }
        let var = sq / n as f64;
        // Discrete OU with dt = 1: x' = 0.85 x + 0.2 ε → var = 0.04 / (1 − 0.85²), lag-1 corr 0.85.
        let want = 0.04 / (1.0 - 0.85 * 0.85);
        assert!((sum / n as f64).abs() < 0.02);
        assert!((var - want).abs() < 0.1 * want, "var {var} vs {want}");
        assert!((lag / sq - 0.85).abs() < 0.02, "corr {}", lag / sq);
    }

    #[test]
    fn reset_restarts_at_zero_and_end_episode_decays_sigma() {
        let cfg = OuConfig {
            sigma_decay_per_episode: 0.5,
            ..OuConfig::default()
        };
        let mut ou = OrnsteinUhlenbeck::new(cfg, 2);
        let mut rng = Rng::new(1);
        let mut out = [0.0; 2];
        ou.sample(&mut rng, &mut out);
        ou.end_episode();
        assert_eq!(ou.sigma(), 0.1);
        assert!(ou.x.iter().all(|&x| x == 0.0));
    }

    #[test]
    fn gaussian_has_the_requested_spread() {
        let g = Gaussian { sigma: 0.3 };
        let mut rng = Rng::new(2);
        let mut out = [0.0f32; 1000];
        g.sample(&mut rng, &mut out);
        let var = out.iter().map(|&v| (v as f64).powi(2)).sum::<f64>() / 1000.0;
        assert!((var.sqrt() - 0.3).abs() < 0.03, "{}", var.sqrt());
    }
}
