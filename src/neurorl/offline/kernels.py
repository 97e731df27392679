r"""Compiled element-wise kernels of the fused critic pass (:mod:`neurorl.offline.nets`).

A critic ensemble's large matrix products stay with PyTorch (MKL); what lies between them, the
bias, ReLU, output head, ReLU masks and bias-gradient sums, is done here in one pass over memory
each, instead of the three to five passes (and kernel launches) that the same steps cost as
separate tensor operations. For CQL the tensors are ``(K, R, H) = (2, 7936, 256)``, 16 MB each,
so every pass saved is about 1 ms of a ~60 ms update.

Shapes: ``K`` critics, ``R = B M`` rows (``M`` actions per state), ``H`` hidden units, ``d_a``
action dimensions. All arrays are C-contiguous numpy views of torch tensors (no copies); every
kernel writes only into the arrays it is given. Single-threaded by design (one CPU thread per
agent, as in the benchmarks).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

import numpy as np
from numpy.typing import NDArray

F = TypeVar("F", bound=Callable[..., Any])

try:
    from numba import njit as _numba_njit  # type: ignore[import-not-found,unused-ignore]

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - numba is a dependency; the critic then uses autograd
    HAVE_NUMBA = False


FAST_MATH = {"reassoc", "contract", "nsz", "arcp"}
"""LLVM fast-math flags: reassociation lets the sums vectorise; no ``nnan``/``ninf``, so NaN and
infinity propagate exactly as in PyTorch (a diverging critic stays visibly NaN)."""


def _jit(function: F) -> F:
    """Compile with numba (cached on disk); without numba, keep the Python function."""
    if not HAVE_NUMBA:  # pragma: no cover
        return function
    return cast(F, _numba_njit(cache=True, fastmath=FAST_MATH, boundscheck=False)(function))


Array = NDArray[Any]


@_jit
def first_layer(state_part: Array, actions: Array, w_action: Array, out: Array) -> None:
    r""":math:`h_1[k, bM+m] = \mathrm{relu}(\text{state\_part}[k, b] + a_{bm} W_a[k])`.

    Args:
        state_part: ``(K, B, H)`` :math:`s W_s + b_1`, once per state.
        actions: ``(B, M, d_a)``.
        w_action: ``(K, d_a, H)``.
        out: ``(K, B M, H)`` first hidden layer.
    """
    n_critics, n_states, width = state_part.shape
    n_actions, action_dim = actions.shape[1], actions.shape[2]
    zero = np.zeros(1, dtype=out.dtype)[0]  # stay in the arrays' precision
    for k in range(n_critics):
        for b in range(n_states):
            for m in range(n_actions):
                r = b * n_actions + m
                for j in range(width):
                    out[k, r, j] = state_part[k, b, j]
                for i in range(action_dim):
                    a = actions[b, m, i]
                    for j in range(width):
                        out[k, r, j] += a * w_action[k, i, j]
                for j in range(width):
                    out[k, r, j] = max(out[k, r, j], zero)


@_jit
def bias_relu(hidden: Array, bias: Array) -> None:
    """``hidden <- relu(hidden + bias)`` in place; ``hidden (K, R, H)``, ``bias (K, H)``."""
    n_critics, n_rows, width = hidden.shape
    zero = np.zeros(1, dtype=hidden.dtype)[0]
    for k in range(n_critics):
        for r in range(n_rows):
            for j in range(width):
                hidden[k, r, j] = max(hidden[k, r, j] + bias[k, j], zero)


@_jit
def bias_relu_head(hidden: Array, bias: Array, w_out: Array, b_out: Array, q: Array) -> None:
    """Last hidden layer and output: ``h <- relu(h + bias)``, ``q = h w_out + b_out``.

    Args:
        hidden: ``(K, R, H)`` pre-activations, replaced by the activations.
        bias: ``(K, H)``.
        w_out: ``(K, H)`` output weights.
        b_out: ``(K,)`` output biases.
        q: ``(K, R)`` output values.
    """
    n_critics, n_rows, width = hidden.shape
    zero = np.zeros(1, dtype=hidden.dtype)[0]
    for k in range(n_critics):
        for r in range(n_rows):
            total = zero
            for j in range(width):
                h = max(hidden[k, r, j] + bias[k, j], zero)
                hidden[k, r, j] = h
                total += h * w_out[k, j]
            q[k, r] = total + b_out[k]


@_jit
def head_backward(
    hidden: Array, grad_q: Array, w_out: Array, grad: Array, grad_w_out: Array, grad_bias: Array
) -> None:
    r"""Backward through the output and the last ReLU, in one pass.

    :math:`G = (\partial q\, w^\top) \odot [h > 0]`, :math:`\partial w = h^\top \partial q`,
    :math:`\partial b = \sum_r G` (the last hidden layer's bias gradient).

    Args:
        hidden: ``(K, R, H)`` last hidden activations (read only).
        grad_q: ``(K, R)``.
        w_out: ``(K, H)``.
        grad: ``(K, R, H)`` output G.
        grad_w_out: ``(K, H)`` output.
        grad_bias: ``(K, H)`` output.
    """
    n_critics, n_rows, width = hidden.shape
    zero = np.zeros(1, dtype=grad.dtype)[0]
    for k in range(n_critics):
        grad_w_out[k, :] = zero
        grad_bias[k, :] = zero
        for r in range(n_rows):
            d = grad_q[k, r]
            for j in range(width):
                h = hidden[k, r, j]
                g = d * w_out[k, j] if h > zero else zero
                grad[k, r, j] = g
                grad_w_out[k, j] += h * d
                grad_bias[k, j] += g


@_jit
def mask_backward(grad: Array, hidden: Array, grad_bias: Array) -> None:
    r"""``grad <- grad * [hidden > 0]`` in place and :math:`\partial b = \sum_r` grad.

    Args:
        grad: ``(K, R, H)`` gradient w.r.t. a hidden layer's output.
        hidden: ``(K, R, H)`` that layer's activations.
        grad_bias: ``(K, H)`` output: that layer's bias gradient.
    """
    n_critics, n_rows, width = grad.shape
    zero = np.zeros(1, dtype=grad.dtype)[0]
    for k in range(n_critics):
        grad_bias[k, :] = zero
        for r in range(n_rows):
            for j in range(width):
                g = grad[k, r, j] if hidden[k, r, j] > zero else zero
                grad[k, r, j] = g
                grad_bias[k, j] += g


@_jit
def first_layer_backward(
    grad: Array,
    hidden: Array,
    actions: Array,
    apply_mask: bool,
    per_state: Array,
    grad_w_action: Array,
) -> None:
    r"""Backward into the first layer: ReLU mask, per-state sums and :math:`\partial W_a`.

    :math:`G_1 = G \odot [h_1 > 0]` (when ``apply_mask``; the head kernel has already masked
    it for a one-layer critic), ``per_state[k, b] =`` :math:`\sum_m G_1[k, bM+m]` (which gives
    :math:`\partial W_s = s^\top` per_state and :math:`\partial b_1`), and
    :math:`\partial W_a[k] = \sum_r a_r^\top G_1[k, r]`.

    Args:
        grad: ``(K, B M, H)``, masked in place.
        hidden: ``(K, B M, H)`` first-layer activations.
        actions: ``(B, M, d_a)``.
        apply_mask: whether to apply the ReLU mask.
        per_state: ``(K, B, H)`` output.
        grad_w_action: ``(K, d_a, H)`` output.
    """
    n_critics, n_states, width = per_state.shape
    n_actions, action_dim = actions.shape[1], actions.shape[2]
    zero = np.zeros(1, dtype=grad.dtype)[0]
    for k in range(n_critics):
        grad_w_action[k, :, :] = zero
        for b in range(n_states):
            for j in range(width):
                per_state[k, b, j] = zero
            for m in range(n_actions):
                r = b * n_actions + m
                if apply_mask:
                    for j in range(width):
                        if not hidden[k, r, j] > zero:
                            grad[k, r, j] = zero
                for j in range(width):
                    per_state[k, b, j] += grad[k, r, j]
                for i in range(action_dim):
                    a = actions[b, m, i]
                    for j in range(width):
                        grad_w_action[k, i, j] += a * grad[k, r, j]
