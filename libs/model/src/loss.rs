//! The training loss: β·KL + 10·(mask BCE + palm position MSE + palm rotation + T terms) + existence BCE.

use candle_core::{D, Tensor};

use crate::batch::Batch;
use crate::cvae::Forward;
use crate::error::ModelError;

/// Weight of the subgoal and palm reconstruction terms.
pub const RECONSTRUCTION_WEIGHT: f64 = 10.0;
/// Weight of the quaternion norm penalty inside the rotation term.
pub const QUATERNION_NORM_WEIGHT: f64 = 0.01;

/// The loss terms of one batch, as numbers (unweighted means; `total` is the weighted sum).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LossTerms {
    /// β·KL + reconstruction.
    pub total: f32,
    /// KL divergence to the unit Gaussian, summed over latent dims and branches, mean over records.
    pub kl: f32,
    /// Mask BCE (0 in `direct_t` mode).
    pub mask: f32,
    /// Palm position MSE, model units squared.
    pub palm_position: f32,
    /// Palm rotation term 1 − ⟨q̂,q⟩² + 0.01(1 − ‖q̂‖)².
    pub palm_rotation: f32,
    /// T position MSE + rotation term (0 in `mask` mode).
    pub transform: f32,
    /// Existence BCE.
    pub existence: f32,
    /// Everything but the KL term: the criterion of early stopping.
    pub reconstruction: f32,
}

/// Numerically stable BCE with logits, elementwise.
fn bce_with_logits(x: &Tensor, y: &Tensor) -> candle_core::Result<Tensor> {
    // max(x, 0) − x y + log(1 + exp(−|x|))
    let soft = (x.abs()?.neg()?.exp()? + 1.0)?.log()?;
    (x.relu()? - (x * y)?)? + soft
}

/// Rotation term of predicted quaternions `q` against unit targets `t` along the last dim.
fn rotation_term(q: &Tensor, t: &Tensor) -> candle_core::Result<Tensor> {
    let norm = (q.sqr()?.sum_keepdim(D::Minus1)? + 1e-12)?.sqrt()?;
    let dot = q
        .broadcast_mul(t)?
        .sum_keepdim(D::Minus1)?
        .broadcast_div(&norm)?;
    let align = (dot.sqr()?.neg()? + 1.0)?;
    let penalty = (norm.neg()? + 1.0)?.sqr()?;
    (align + (penalty * QUATERNION_NORM_WEIGHT)?)?.squeeze(D::Minus1)
}

/// The loss of a forward pass on `batch` with KL weight `beta`: the differentiable total and its terms.
pub fn loss(
    forward: &Forward,
    batch: &Batch,
    beta: f64,
) -> Result<(Tensor, LossTerms), ModelError> {
    let d = &forward.decoded;
    let t = &batch.targets;
    let zero = || Tensor::zeros((), candle_core::DType::F32, &candle_core::Device::Cpu);
    let mut kl = zero()?;
    for (mu, logvar) in &forward.posteriors {
        // 0.5 Σ (μ² + σ² − 1 − log σ²)
        let per = ((mu.sqr()? + logvar.exp()?)? - logvar)?.affine(0.5, -0.5)?;
        kl = (kl + per.sum(1)?.mean(0)?)?;
    }
    let mask = match &d.mask_logits {
        Some(logits) => bce_with_logits(logits, &t.mask)?.mean_all()?,
        None => zero()?,
    };
    let transform = match &d.transform {
        Some(pred) => {
            let pos = (pred.narrow(1, 0, 3)? - t.transform.narrow(1, 0, 3)?)?
                .sqr()?
                .mean(1)?;
            let rot = rotation_term(&pred.narrow(1, 3, 4)?, &t.transform.narrow(1, 3, 4)?)?;
            (pos + rot)?.mean(0)?
        }
        None => zero()?,
    };
    // Palm terms over every point's proposal, weighted by the palm's presence in the record.
    let points = batch.points as f64;
    let presence_sum = (t.presence.sum_all()?.to_scalar::<f32>()? as f64).max(1.0);
    let weighted_mean = |x: &Tensor| -> candle_core::Result<Tensor> {
        x.broadcast_mul(&t.presence)?.sum_all()? / (points * presence_sum)
    };
    let palms = &d.palms;
    let position = palms
        .narrow(3, 0, 3)?
        .broadcast_sub(&t.palms.narrow(3, 0, 3)?)?
        .sqr()?
        .mean(D::Minus1)?;
    let palm_position = weighted_mean(&position)?;
    let target_q = t.palms.narrow(3, 3, 4)?;
    let palm_rotation = weighted_mean(&rotation_term(&palms.narrow(3, 3, 4)?, &target_q)?)?;
    let existence = weighted_mean(&bce_with_logits(&d.existence_logits, &t.existence)?)?;
    let reconstruction =
        ((((&mask + &palm_position)? + &palm_rotation)? + &transform)? * RECONSTRUCTION_WEIGHT)?;
    let reconstruction = (reconstruction + &existence)?;
    let total = (&reconstruction + (&kl * beta)?)?;
    let value = |t: &Tensor| t.to_scalar::<f32>();
    let terms = LossTerms {
        total: value(&total)?,
        kl: value(&kl)?,
        mask: value(&mask)?,
        palm_position: value(&palm_position)?,
        palm_rotation: value(&palm_rotation)?,
        transform: value(&transform)?,
        existence: value(&existence)?,
        reconstruction: value(&reconstruction)?,
    };
    Ok((total, terms))
}
