//! What every op's autodiff side shares: recording its output in the graph, and registering the gradients its
//! backward computes.

use std::fmt::Debug;

use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, NodeGuard, Ops, OpsKind};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, Backend};

/// `output`, computed by the inner backend from `parents`, as the output of `op` in the autodiff graph. `state`
/// builds what the backward keeps, and is called only when some parent takes a gradient.
pub fn record<B, C, O, const N: usize>(
    op: O,
    parents: [NodeGuard; N],
    output: FloatTensor<B>,
    state: impl FnOnce(&FloatTensor<B>) -> O::State,
) -> FloatTensor<Autodiff<B, C>>
where
    B: Backend,
    C: CheckpointStrategy,
    O: Backward<B, N>,
    O::State: Clone + Send + Debug + 'static,
{
    match op.prepare::<C>(parents).compute_bound().stateful() {
        OpsKind::Tracked(prep) => {
            let state = state(&output);
            prep.finish(state, output)
        }
        OpsKind::UnTracked(prep) => prep.finish(output),
    }
}

/// An op's backward: `gradients(state, output_grad, wanted)` gives each parent's gradient, where `wanted[i]` says
/// whether parent i takes one, and each that is given to a parent that takes one is registered.
pub fn backpropagate<B: Backend, S, const N: usize>(
    ops: Ops<S, N>,
    grads: &mut Gradients,
    gradients: impl FnOnce(&S, FloatTensor<B>, [bool; N]) -> [Option<FloatTensor<B>>; N],
) {
    let grad = grads.consume::<B>(&ops.node);
    let wanted = ops.parents.each_ref().map(Option::is_some);
    let computed = gradients(&ops.state, grad, wanted);
    for (parent, gradient) in ops.parents.into_iter().zip(computed) {
        if let (Some(node), Some(gradient)) = (parent, gradient) {
            grads.register::<B>(node.id, gradient);
        }
    }
}
