//! Adam as one pass over each parameter's values, for [`AdamConfig`]s without AMSGrad or weight decay.
//!
//! Burn's Adam is twelve tensor ops per parameter, each a pass over memory and an allocation. On these small
//! networks that was a fifth of a training step. This is the same update, the same state (so records load either
//! way), run on the host buffers that the CPU backends hand out without copying when they hold the only reference.
//!
//! The Learner steps a clone of its model (`Learner::optimizer_step` calls `self.model().optimize(..)`), so every
//! parameter arrives shared and must be copied. ndarray's `into_data` copies a shared array element by element
//! through its n-dimensional iterator, which was a fifth of a `configs/partnet.json` GNN step;
//! [`UnsharedBackend::unshared`] makes that copy one `memcpy` first.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Dispatch, Flex, NdArray, backend_extension};
use burn::optim::{
    AdamConfig, AdamState, AdaptiveMomentumState, LearningRate, ModuleOptimizer, Optimizer,
};
use burn::prelude::*;
use burn::tensor::DType;

use super::host::HostBuffers;

#[backend_extension(NdArray, Flex)]
pub trait UnsharedBackend: Backend {
    /// `tensor` with a buffer no other tensor holds: itself when it has one, else a row-major copy.
    fn unshared(tensor: FloatTensor<Self>) -> FloatTensor<Self>;
}

impl UnsharedBackend for NdArray {
    fn unshared(tensor: FloatTensor<Self>) -> FloatTensor<Self> {
        <Self as HostBuffers>::unshared(tensor)
    }
}

impl UnsharedBackend for Flex {
    fn unshared(tensor: FloatTensor<Self>) -> FloatTensor<Self> {
        <Self as HostBuffers>::unshared(tensor)
    }
}

/// [`UnsharedBackend::unshared`] on a tensor of a backend with host buffers.
fn unshared<const D: usize>(tensor: Tensor<D>) -> Tensor<D> {
    Tensor::from_dispatch(<Dispatch as UnsharedBackend>::unshared(
        tensor.into_dispatch(),
    ))
}

/// The optimizer `config` asks for: [`FusedAdam`] where it computes the same update as Burn's Adam, Burn's Adam
/// otherwise (AMSGrad, weight decay, or a config that does not read back).
pub fn adam_optimizer(config: &AdamConfig) -> ModuleOptimizer {
    let Some(fused) = FusedAdam::from_config(config) else {
        return config.init();
    };
    let clipping = serde_json::to_value(config)
        .ok()
        .and_then(|v| v.get("grad_clipping").cloned())
        .and_then(|v| {
            serde_json::from_value::<Option<burn::optim::grad_clipping::GradientClippingConfig>>(v)
                .ok()
        })
        .flatten();
    let optim = ModuleOptimizer::from(fused);
    match clipping {
        Some(c) => optim.with_grad_clipping(c.init()),
        None => optim,
    }
}

/// Gradients and moments below these are taken as zero, so that no product in the loop is subnormal.
///
/// Subnormal arithmetic is about a hundred times slower on x86. SAC's critics hold many weights whose gradient
/// is zero (inputs that stay 0, dead ReLUs); their second moments decay by β₂ per step through the subnormal
/// range for thousands of steps, and that made Adam 60% of a SAC update. What is flushed moves a parameter by at
/// most lr·1e-16/ε, far below f32 resolution at any weight's scale.
pub const TINY_GRAD: f32 = 1e-15;
pub const TINY_MOMENT: f32 = 1e-30;

/// Values from which a parameter's update is split in two, half on [`crate::ops::helper_thread`]'s thread.
const SPLIT_MIN: usize = 1 << 15;

fn flush(x: f32, tiny: f32) -> f32 {
    if x.abs() < tiny { 0.0 } else { x }
}

/// Adam's update for f32 parameters in one loop; other dtypes, and backends without host buffers, go through
/// Burn's Adam.
#[derive(Clone)]
pub struct FusedAdam {
    beta_1: f32,
    beta_2: f32,
    epsilon: f32,
    /// For what the fused loop does not handle.
    fallback: burn::optim::Adam,
}

impl FusedAdam {
    /// `None` when `config` uses AMSGrad or weight decay, which the fused loop does not implement.
    pub fn from_config(config: &AdamConfig) -> Option<Self> {
        let value = serde_json::to_value(config).ok()?;
        let number = |key: &str| value.get(key)?.as_f64().map(|v| v as f32);
        if value.get("amsgrad")?.as_bool()? || !value.get("weight_decay")?.is_null() {
            return None;
        }
        Some(Self {
            beta_1: number("beta_1")?,
            beta_2: number("beta_2")?,
            epsilon: number("epsilon")?,
            fallback: config.build(),
        })
    }
}

impl Optimizer for FusedAdam {
    type State<const D: usize> = AdamState<D>;

    fn step<const D: usize>(
        &self,
        lr: LearningRate,
        tensor: Tensor<D>,
        grad: Tensor<D>,
        state: Option<Self::State<D>>,
    ) -> (Tensor<D>, Option<Self::State<D>>) {
        let f32s = |t: &Tensor<D>| t.dtype() == DType::F32;
        let state_f32 = state
            .as_ref()
            .is_none_or(|s| f32s(&s.momentum.moment_1) && f32s(&s.momentum.moment_2));
        // On a backend without host buffers, `into_data` would be a round trip to the device and back.
        if !(f32s(&tensor) && f32s(&grad) && state_f32 && crate::ops::host_ops(&tensor.device())) {
            return self.fallback.step(lr, tensor, grad, state);
        }
        let device = tensor.device();
        let shape = tensor.shape();
        let (time, mut m, mut v) = match state {
            Some(s) => (
                s.momentum.time + 1,
                unshared(s.momentum.moment_1).into_data(),
                unshared(s.momentum.moment_2).into_data(),
            ),
            None => {
                let zeros = Tensor::<D>::zeros(shape, &device).into_data();
                (1, zeros.clone(), zeros)
            }
        };
        let (mut p, g) = (unshared(tensor).into_data(), unshared(grad).into_data());
        let (Ok(ps), Ok(gs), Ok(ms), Ok(vs)) = (
            p.as_mut_slice::<f32>(),
            g.as_slice::<f32>(),
            m.as_mut_slice::<f32>(),
            v.as_mut_slice::<f32>(),
        ) else {
            unreachable!("every dtype was checked to be f32");
        };
        let t = time as i32;
        let correction_2 = (1.0 - self.beta_2.powi(t)).sqrt();
        let factor = correction_2 / (1.0 - self.beta_1.powi(t));
        let eps = self.epsilon * correction_2;
        let lr = lr as f32;
        let (b1, b2) = (self.beta_1, self.beta_2);
        let update = |ps: &mut [f32], gs: &[f32], ms: &mut [f32], vs: &mut [f32]| {
            for (((p, &g), m), v) in ps.iter_mut().zip(gs).zip(ms.iter_mut()).zip(vs.iter_mut()) {
                let g = flush(g, TINY_GRAD);
                *m = flush(*m, TINY_MOMENT) * b1 + g * (1.0 - b1);
                *v = flush(*v, TINY_MOMENT) * b2 + g * g * (1.0 - b2);
                *p -= *m * factor / (v.sqrt() + eps) * lr;
            }
        };
        if ps.len() < SPLIT_MIN {
            update(ps, gs, ms, vs);
        } else {
            // Each half of the parameter on its own core: the loop is its square roots and divisions.
            let half = ps.len() / 2;
            let (p0, p1) = ps.split_at_mut(half);
            let (m0, m1) = ms.split_at_mut(half);
            let (v0, v1) = vs.split_at_mut(half);
            let (g0, g1) = gs.split_at(half);
            crate::ops::helper_thread::join(|| update(p0, g0, m0, v0), || update(p1, g1, m1, v1));
        }
        let tensor = |data| Tensor::<D>::from_data(data, &device);
        let momentum = AdaptiveMomentumState::new(time, tensor(m), tensor(v));
        (tensor(p), Some(AdamState::new(momentum)))
    }

    fn to_device<const D: usize>(mut state: Self::State<D>, device: &Device) -> Self::State<D> {
        state.momentum = state.momentum.to_device(device);
        state
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::{Linear, LinearConfig};
    use burn::optim::GradientsParams;

    fn values(model: &Linear) -> Vec<f32> {
        let mut out: Vec<f32> = model.weight.val().into_data().try_to_vec_as().unwrap();
        out.extend(
            model
                .bias
                .as_ref()
                .unwrap()
                .val()
                .into_data()
                .try_to_vec_as::<f32>()
                .unwrap(),
        );
        out
    }

    /// `steps` steps of `optim` on a fixed input, the gradient's scale changing each step.
    fn train(optim: &mut ModuleOptimizer, model: Linear, steps: &[f32]) -> Linear {
        train_keeping(optim, model, steps, false)
    }

    /// [`train`]; with `keep`, a clone of the model is held through every step, as the Learner holds one, and
    /// must come out of the step unchanged.
    fn train_keeping(
        optim: &mut ModuleOptimizer,
        mut model: Linear,
        steps: &[f32],
        keep: bool,
    ) -> Linear {
        let device = model.weight.val().device();
        let width = model.weight.dims()[0];
        let inputs = (0..2 * width)
            .map(|i| ((i * 7 % 11) as f32 - 5.0) / 4.0)
            .collect();
        let input = Tensor::<2>::from_data(TensorData::new(inputs, [2, width]), &device);
        for &scale in steps {
            let loss = model.forward(input.clone()).powi_scalar(2).sum() * scale;
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            let kept = keep.then(|| (model.clone(), values(&model)));
            model = optim.step(1e-2, model, grads);
            if let Some((kept, before)) = kept {
                assert_eq!(
                    values(&kept),
                    before,
                    "the step wrote into a buffer the clone shares"
                );
            }
        }
        model
    }

    fn close(a: &[f32], b: &[f32]) {
        assert_eq!(a.len(), b.len());
        for (a, b) in a.iter().zip(b) {
            assert!((a - b).abs() <= 1e-6 * (1.0 + b.abs()), "{a} vs {b}");
        }
    }

    /// With `keep`, a clone of the model is held through every step, as the Learner holds one.
    #[test]
    fn fused_adam_takes_burns_adam_steps_with_and_without_a_kept_clone() {
        for choice in [
            crate::device::DeviceChoice::Ndarray,
            crate::device::DeviceChoice::Flex,
        ] {
            // A weight small enough for one loop and one that is split over two threads.
            for ((input, output), keep) in [(3, 4), (256, 160)]
                .into_iter()
                .flat_map(|size| [(size, false), (size, true)])
            {
                let device = choice.device().autodiff();
                let model = LinearConfig::new(input, output).init(&device);
                let steps = [1.0, 0.3, -2.0, 0.01, 1.0];
                let config = AdamConfig::new().with_epsilon(1e-6);
                let burns = train(&mut config.init(), model.clone(), &steps);
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(2)
                    .build()
                    .unwrap();
                let ours = pool.install(|| {
                    train_keeping(&mut adam_optimizer(&config), model.clone(), &steps, keep)
                });
                close(&values(&ours), &values(&burns));
                assert_ne!(values(&ours), values(&model), "the weights moved");
            }
        }
    }

    #[test]
    fn a_shared_ndarray_buffer_is_copied_once_and_an_unshared_one_kept() {
        use burn::backend::ndarray::NdArrayTensor;
        let buffer = |t: &NdArrayTensor| match t {
            NdArrayTensor::F32(storage) => (storage.view().as_ptr(), storage.is_unique()),
            _ => unreachable!("an f32 tensor"),
        };
        let tensor =
            NdArrayTensor::from_data(TensorData::new(vec![1.0f32, -2.0, 3.0, 0.5], [2, 2]));
        let (pointer, unique) = buffer(&tensor);
        assert!(unique);
        let kept = tensor.clone();
        let copy = <NdArray as HostBuffers>::unshared(tensor);
        assert!(buffer(&copy).1, "the copy holds its own buffer");
        assert_ne!(buffer(&copy).0, pointer);
        let values = |t: &NdArrayTensor| NdArray::with_values(t, |_, v| v.to_vec());
        assert_eq!(values(&copy), values(&kept));
        drop(kept);
        let (copy_pointer, _) = buffer(&copy);
        let same = <NdArray as HostBuffers>::unshared(copy);
        assert_eq!(
            buffer(&same),
            (copy_pointer, true),
            "a buffer of its own is not copied"
        );
    }

    #[test]
    fn fused_adam_resumes_from_burns_adam_record() {
        let device = crate::device::DeviceChoice::Flex.device().autodiff();
        let model = LinearConfig::new(3, 4).init(&device);
        let config = AdamConfig::new();
        let mut burns = config.init();
        let model = train(&mut burns, model, &[1.0, -0.5]);
        let bytes = burns.into_bytes().unwrap();
        let expected = train(&mut burns, model.clone(), &[0.2]);
        let mut resumed = adam_optimizer(&config).from_bytes(bytes).unwrap();
        let actual = train(&mut resumed, model, &[0.2]);
        close(&values(&actual), &values(&expected));
    }

    #[test]
    fn vanishing_moments_become_zero_not_subnormal() {
        let device = crate::device::DeviceChoice::Flex.device();
        let adam = FusedAdam::from_config(&AdamConfig::new()).unwrap();
        let t = |v: [f32; 3]| Tensor::<1>::from_floats(v, &device);
        let moments =
            AdaptiveMomentumState::new(100, t([1e-31, 1e-31, 1e-3]), t([1e-31, 1e-31, 1e-3]));
        let state = AdamState::new(moments);
        let (_, state) = adam.step(1e-3, t([0.5; 3]), t([1e-16, 0.0, 0.0]), Some(state));
        let state = state.unwrap();
        let read = |x: Tensor<1>| x.into_data().try_to_vec::<f32>().unwrap();
        let (m, v) = (read(state.momentum.moment_1), read(state.momentum.moment_2));
        assert_eq!((m[0], m[1], v[0], v[1]), (0.0, 0.0, 0.0, 0.0));
        assert!(m.iter().chain(&v).all(|x| *x == 0.0 || x.is_normal()));
        assert!((m[2] - 0.9e-3).abs() < 1e-9 && (v[2] - 0.999e-3).abs() < 1e-9);
    }

    #[test]
    fn amsgrad_and_weight_decay_stay_with_burns_adam() {
        assert!(FusedAdam::from_config(&AdamConfig::new()).is_some());
        assert!(FusedAdam::from_config(&AdamConfig::new().with_amsgrad(true)).is_none());
        let decay = burn::optim::decay::WeightDecayConfig::new(1e-2);
        assert!(
            FusedAdam::from_config(&AdamConfig::new().with_weight_decay(Some(decay))).is_none()
        );
    }
}
