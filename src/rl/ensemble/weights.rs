//! Learned ensemble weights (paper §VII, future work 2): the executed action is
//! Σ_j softmax(z)_j μ_j(s) and the K logits z are trained to maximise the critics' value of
//! that weighted action. See difference 8 in the parent module.

use super::{put_cols, Ensemble, ACTION_DIM, MAX_MEMBERS};
use crate::nn::NnError;
use crate::rl::nets::ensure_len;

/// softmax(z) written into `out`, through `libm::expf` for cross-platform identity.
pub(super) fn softmax(z: &[f32], out: &mut [f32]) {
    let max = z.iter().fold(f32::NEG_INFINITY, |m, &v| m.max(v));
    let mut sum = 0.0;
    for (o, &v) in out.iter_mut().zip(z) {
        *o = libm::expf(v - max);
        sum += *o;
    }
    out.iter_mut().for_each(|o| *o /= sum);
}

impl Ensemble {
    /// Fills `grad_z` with dL/dz for L = −mean_k mean_i Q_k(s_i, ā_i, …, ā_i), where
    /// ā = Σ_j softmax(z)_j μ_j(s), and returns −L (the objective being maximised).
    pub(super) fn weight_gradient(&mut self, s: &[f32], n: usize) -> Result<f32, NnError> {
        let k_members = self.members.len();
        let aw = ACTION_DIM * k_members;
        let mut w = [0.0f32; MAX_MEMBERS];
        self.weights_into(&mut w[..k_members]);
        ensure_len(&mut self.joint2, n * aw);
        ensure_len(&mut self.joint_pi, n * aw);
        ensure_len(&mut self.abar, n * ACTION_DIM);
        ensure_len(&mut self.da, n * ACTION_DIM);
        ensure_len(&mut self.dq, n);
        let mu = &mut self.joint2[..n * aw];
        let tiled = &mut self.joint_pi[..n * aw];
        let abar = &mut self.abar[..n * ACTION_DIM];
        let g_abar = &mut self.da[..n * ACTION_DIM];
        let dq = &mut self.dq[..n];

        // μ_j(s) for every member and the weighted action ā.
        abar.fill(0.0);
        for (j, m) in self.members.iter_mut().enumerate() {
            let a = m.actor.net.forward(s, &[], n)?;
            put_cols(mu, aw, j * ACTION_DIM, a, ACTION_DIM);
            abar.iter_mut().zip(a).for_each(|(b, &v)| *b += w[j] * v);
        }
        for (row, a) in tiled
            .chunks_exact_mut(aw)
            .zip(abar.chunks_exact(ACTION_DIM))
        {
            for slot in row.chunks_exact_mut(ACTION_DIM) {
                slot.copy_from_slice(a);
            }
        }

        // dL/dā, summed over every critic and every action slot ā occupies.
        g_abar.fill(0.0);
        dq.fill(-1.0 / (n * k_members) as f32);
        let mut objective = 0.0;
        for m in self.members.iter_mut() {
            let c0 = &mut m.critics[0];
            let q = c0.net.forward(s, tiled, n)?;
            objective += q.iter().sum::<f32>() / (n * k_members) as f32;
            let dl_dall = c0.net.backward_extra(dq, n)?;
            for (g, row) in g_abar
                .chunks_exact_mut(ACTION_DIM)
                .zip(dl_dall.chunks_exact(aw))
            {
                for slot in row.chunks_exact(ACTION_DIM) {
                    g[0] += slot[0];
                    g[1] += slot[1];
                }
            }
        }

        // dā/dz_j = w_j (μ_j − ā)  (softmax Jacobian)
        for (j, gz) in self.grad_z.iter_mut().enumerate() {
            let mut sum = 0.0;
            for ((g, a), murow) in g_abar
                .chunks_exact(ACTION_DIM)
                .zip(abar.chunks_exact(ACTION_DIM))
                .zip(mu.chunks_exact(aw))
            {
                let mj = &murow[j * ACTION_DIM..][..ACTION_DIM];
                sum += g[0] * (mj[0] - a[0]) + g[1] * (mj[1] - a[1]);
            }
            *gz = w[j] * sum;
        }
        Ok(objective)
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::cfg;
    use super::super::EnsembleConfig;
    use super::*;
    use crate::rl::Backbone;
    use crate::rng::Rng;

    #[test]
    fn weight_gradient_matches_finite_differences() {
        let mut e = Ensemble::new(
            EnsembleConfig {
                learned_weights: true,
                ..cfg(3, Backbone::Ddpg)
            },
            3,
            4,
        )
        .unwrap();
        // Give the critics a non-trivial slope in the actions.
        for m in e.members.iter_mut() {
            let last = m.critics[0].net.layer_count() - 1;
            m.critics[0]
                .net
                .layer_params_mut(last)
                .iter_mut()
                .for_each(|v| *v *= 300.0);
        }
        e.logits.copy_from_slice(&[0.3, -0.2, 0.5]);
        let mut rng = Rng::new(6);
        let n = 8;
        let s: Vec<f32> = (0..n * 3).map(|_| rng.uniform_f32(-1.0, 1.0)).collect();
        e.weight_gradient(&s, n).unwrap();
        let g = e.grad_z.clone();
        let h = 1e-2;
        for (j, &gj) in g.iter().enumerate() {
            let z = e.logits[j];
            e.logits[j] = z + h;
            let jp = e.weight_gradient(&s, n).unwrap() as f64;
            e.logits[j] = z - h;
            let jm = e.weight_gradient(&s, n).unwrap() as f64;
            e.logits[j] = z;
            // grad_z is of the loss −objective.
            let num = -(jp - jm) / (2.0 * h as f64);
            assert!(
                (num - gj as f64).abs() < 1e-4 + 2e-2 * num.abs(),
                "logit {j}: {num} vs {gj}"
            );
        }
        assert!(g.iter().any(|v| v.abs() > 1e-5), "degenerate test: {g:?}");
    }
}
