r"""Networks for offline deep RL: fused critic ensembles, deterministic and tanh-Gaussian actors.

All parameters are initialised from an explicit :class:`torch.Generator` with the
:class:`torch.nn.Linear` default law, :math:`U(-1/\sqrt{\text{fan\_in}}, 1/\sqrt{\text{fan\_in}})`
for weights and biases (the report's listings use ``nn.Linear`` defaults, App. A.1-A.5).

The twin critics of TD3 and SAC are one :class:`CriticEnsemble`: the ``K`` critics' weights are
stacked as ``(K, in, out)`` tensors and evaluated with batched matrix products, so the two critics
cost one kernel per layer instead of two. The first layer is split into a state part and an
action part, :math:`W_1 [s; a] = W_s s + W_a a`, so that when ``M`` actions are scored at the same
state (CQL's 30 sampled actions plus the data action) the state part is computed once per state.
This is the same function as two separate ``Linear`` stacks on ``cat([s, a])``; only the
arithmetic is shared. Its forward and backward passes are written by hand
(:class:`_FusedCritic`), with the steps between the matrix products in the one-pass kernels of
:mod:`neurorl.offline.kernels`; ordinary autograd gives the same values and gradients (tested).
"""

from __future__ import annotations

import itertools
import math
import weakref
from collections.abc import Sequence
from typing import Any, NamedTuple

import torch
from torch import Tensor, nn
from torch.nn import functional as F

from neurorl.offline import kernels

LOG_STD_MIN = -20.0
"""Lower clamp of the SAC actor's log standard deviation (BY571, report App. A.4)."""
LOG_STD_MAX = 2.0
"""Upper clamp of the SAC actor's log standard deviation."""


def _uniform_(tensor: Tensor, fan_in: int, generator: torch.Generator) -> Tensor:
    bound = 1.0 / math.sqrt(fan_in)
    with torch.no_grad():
        return tensor.uniform_(-bound, bound, generator=generator)


def make_linear(n_in: int, n_out: int, generator: torch.Generator) -> nn.Linear:
    """A ``Linear`` layer initialised from ``generator`` (never the global RNG)."""
    layer = nn.Linear(n_in, n_out, device="meta").to_empty(device="cpu")
    _uniform_(layer.weight, n_in, generator)
    _uniform_(layer.bias, n_in, generator)
    return layer


def make_mlp(
    n_in: int, hidden: Sequence[int], n_out: int, generator: torch.Generator
) -> nn.Sequential:
    """ReLU MLP ``n_in -> hidden... -> n_out`` with a linear output."""
    layers: list[nn.Module] = []
    sizes = [n_in, *hidden]
    for a, b in itertools.pairwise(sizes):
        layers += [make_linear(a, b, generator), nn.ReLU()]
    layers.append(make_linear(sizes[-1], n_out, generator))
    return nn.Sequential(*layers)


class CriticEnsemble(nn.Module):
    r"""``K`` independent critics :math:`Q_k(s, a)`, evaluated together (module docstring).

    Two evaluation paths compute the same function and gradients:

    * :meth:`forward` (the default for CPU tensors outside autocast): one
      :class:`torch.autograd.Function` with a hand-written backward pass (:class:`_FusedCritic`).
      Activations live in buffers reused from call to call (a fresh 16 MB ``(K, B M, H)`` tensor
      per layer and call costs page faults and cold-cache writes), bias, ReLU and mask steps run
      in one-pass kernels, and weight gradients are skipped when the parameters are frozen
      (``frozen=True``, as in actor losses).
    * :meth:`autograd_forward`: the same arithmetic with ordinary autograd; used under
      ``torch.autocast`` (bfloat16) and as the tests' reference for the fused path.

    :meth:`forward_pass` and :meth:`backward_pass` expose the fused pass's two halves outside
    autograd, for update rules that write the critic's gradients by hand (TD3+BC's update).

    Args:
        obs_dim: state dimension :math:`d_s`.
        action_dim: action dimension :math:`d_a`.
        hidden: hidden widths (default two layers of 256, spec §1.4).
        n_critics: ``K`` (2 for TD3/SAC twin critics).
        generator: source of the initial weights.
    """

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        hidden: Sequence[int],
        n_critics: int,
        generator: torch.Generator,
    ) -> None:
        super().__init__()
        if not hidden:
            raise ValueError("a critic needs at least one hidden layer")
        k, fan_in = n_critics, obs_dim + action_dim
        self.n_critics = n_critics
        self.w_state = nn.Parameter(
            _uniform_(torch.empty(k, obs_dim, hidden[0]), fan_in, generator)
        )
        self.w_action = nn.Parameter(
            _uniform_(torch.empty(k, action_dim, hidden[0]), fan_in, generator)
        )
        self.b_in = nn.Parameter(_uniform_(torch.empty(k, 1, hidden[0]), fan_in, generator))
        weights, biases = [], []
        for a, b in zip(hidden, [*hidden[1:], 1], strict=True):
            weights.append(nn.Parameter(_uniform_(torch.empty(k, a, b), a, generator)))
            biases.append(nn.Parameter(_uniform_(torch.empty(k, 1, b), a, generator)))
        self.weights = nn.ParameterList(weights)
        self.biases = nn.ParameterList(biases)
        self.workspace = _Workspace()
        # the layer order of the fused pass, built once (iterating a ParameterList is slow);
        # parameters keep their identity under load_state_dict and dtype/device moves
        self._parameter_order: tuple[nn.Parameter, ...] = (
            self.w_state,
            self.w_action,
            self.b_in,
            *itertools.chain.from_iterable(zip(self.weights, self.biases, strict=True)),
        )

    def forward(
        self,
        obs: Tensor,
        actions: Tensor,
        members: slice | None = None,
        frozen: bool = False,
    ) -> Tensor:
        """Q-values of ``M`` actions per state.

        Args:
            obs: ``(B, d_s)`` states.
            actions: ``(B, d_a)`` (one action per state) or ``(B, M, d_a)``.
            members: evaluate only these critics (e.g. ``slice(0, 1)`` for TD3's Q1).
            frozen: treat the parameters as constants: gradients flow to ``obs`` and ``actions``
                only (actor losses), and the weight gradients are not computed at all.

        Returns:
            ``(K, B)`` for 2-D ``actions``, else ``(K, B, M)``.
        """
        single, acts, params = self._call_inputs(actions, members, frozen)
        if torch.is_autocast_enabled("cpu") or obs.device.type != "cpu":
            q = _critic_autograd(obs, acts, params)
        elif not torch.is_grad_enabled() or not (
            obs.requires_grad or acts.requires_grad or any(p.requires_grad for p in params)
        ):  # nothing to differentiate: skip the autograd node (the lease ends right here)
            q = _fused_forward(obs, acts, self.workspace, params)[0]
        else:
            q = _FusedCritic.apply(obs, acts, self.workspace, *params)  # type: ignore[no-untyped-call]
        return q[..., 0] if single else q

    def autograd_forward(
        self, obs: Tensor, actions: Tensor, members: slice | None = None, frozen: bool = False
    ) -> Tensor:
        """:meth:`forward` through ordinary autograd (the reference for the fused path)."""
        single, acts, params = self._call_inputs(actions, members, frozen)
        q = _critic_autograd(obs, acts, params)
        return q[..., 0] if single else q

    def forward_pass(
        self, obs: Tensor, actions: Tensor, members: slice | None = None
    ) -> tuple[Tensor, CriticPass]:
        """Q-values outside autograd, and the pass that :meth:`backward_pass` differentiates.

        For update rules that write their gradients by hand (TD3+BC's update): the same
        arithmetic as :meth:`forward` without an autograd graph. Inputs and parameters are
        taken as constants; the activation buffers are held until the returned pass is
        differentiated or dropped.
        """
        single, acts, params = self._call_inputs(actions, members, frozen=True)
        obs, acts = obs.detach(), acts.detach()
        q, lease = _fused_forward(obs, acts, self.workspace, params)
        return (q[..., 0] if single else q), CriticPass(obs, acts, params, lease, single)

    def backward_pass(
        self,
        cached: CriticPass,
        grad_q: Tensor,
        weight_grads: bool = True,
        input_grads: tuple[bool, bool] = (False, False),
    ) -> tuple[Tensor | None, Tensor | None, list[Tensor | None]]:
        r"""Vector-Jacobian product of a :meth:`forward_pass`, once per pass.

        Args:
            cached: the pass.
            grad_q: :math:`\partial L / \partial q`, the shape of the pass's Q-values.
            weight_grads: compute the parameter gradients.
            input_grads: compute ``(d obs, d actions)``.

        Returns:
            ``(d obs, d actions, gradients in member_parameters order)``, ``None`` where not
            computed; ``d actions`` has the shape of the pass's actions.
        """
        grad_obs, grad_acts, grads = _fused_backward(cached, grad_q, weight_grads, input_grads)
        if grad_acts is not None and cached.single:
            grad_acts = grad_acts[:, 0]
        return grad_obs, grad_acts, grads

    def _call_inputs(
        self, actions: Tensor, members: slice | None, frozen: bool
    ) -> tuple[bool, Tensor, list[Tensor]]:
        """``(one action per state?, (B, M, d_a) actions, parameters)`` for both paths."""
        single = actions.dim() == 2
        params = self.member_parameters(members)
        if frozen:
            params = [p.detach() for p in params]
        return single, actions.unsqueeze(1) if single else actions, params

    def member_parameters(self, members: slice | None = None) -> list[Tensor]:
        """``[w_state, w_action, b_in, W_1, b_1, ..., W_out, b_out]`` of the selected critics."""
        params = self._parameter_order
        if members is None:
            return list(params)  # not sliced: a full slice costs a zero-filled gradient copy
        return [p[members] for p in params]


def _critic_autograd(obs: Tensor, acts: Tensor, params: Sequence[Tensor]) -> Tensor:
    """``(K, B, M)`` Q-values with ordinary autograd (``acts`` is ``(B, M, d_a)``)."""
    w_state, w_action, b_in, *layers = params
    k = w_state.shape[0]
    batch, n_actions, _ = acts.shape
    state_part = torch.baddbmm(b_in, obs.unsqueeze(0).expand(k, -1, -1), w_state)
    action_part = torch.matmul(acts.reshape(batch * n_actions, -1), w_action)
    hidden = action_part.view(k, batch, n_actions, -1) + state_part.unsqueeze(2)
    h = hidden.relu().view(k, batch * n_actions, -1)
    n_layers = len(layers) // 2
    for i in range(n_layers):
        h = torch.baddbmm(layers[2 * i + 1], h, layers[2 * i])
        if i < n_layers - 1:
            h = h.relu()
    return h.view(k, batch, n_actions)


class _Workspace:
    """Activation buffers of the fused critic, reused across calls.

    A buffer set is leased to one forward pass and returns to the pool when the autograd graph
    holding the lease is freed (after its backward pass, or when the loss is dropped). A second
    forward of the same shape before that gets new buffers, so leases never alias. Only the
    ``max_shapes`` most recent shapes are pooled, so evaluating many batch sizes does not hoard
    memory.
    """

    def __init__(self, max_shapes: int = 4) -> None:
        self.max_shapes = max_shapes
        self.free: dict[tuple[Any, ...], list[_BufferSet]] = {}

    def lease(self, n_critics: int, rows: int, widths: Sequence[int], dtype: torch.dtype) -> _Lease:
        key = (n_critics, rows, tuple(widths), dtype)
        pool = self.free.pop(key, [])
        self.free[key] = pool  # most recently used last
        while len(self.free) > self.max_shapes:
            del self.free[next(iter(self.free))]
        buffers = pool.pop() if pool else _BufferSet(n_critics, rows, widths, dtype)
        return _Lease(buffers, pool)


class _BufferSet:
    """``L + 1`` flat buffers of ``K R max(H)`` values, with cached ``(K, R, H)`` views.

    Buffer ``j < L`` holds hidden layer ``j + 1``; the last is the spare of the backward pass.
    Each view comes as a tensor and as a numpy array over the same memory (for the kernels).
    """

    def __init__(self, n_critics: int, rows: int, widths: Sequence[int], dtype: torch.dtype):
        self.shape = (n_critics, rows)
        size = n_critics * rows * max(widths)
        self.flat = [torch.empty(size, dtype=dtype) for _ in range(len(widths) + 1)]
        self.views: dict[tuple[int, int], tuple[Tensor, Any]] = {}

    def view(self, index: int, width: int) -> tuple[Tensor, Any]:
        """``(K, R, width)`` block at the front of flat buffer ``index`` (tensor, numpy)."""
        cached = self.views.get((index, width))
        if cached is None:
            k, rows = self.shape
            block = self.flat[index][: k * rows * width].view(k, rows, width)
            cached = self.views[(index, width)] = (block, block.numpy())
        return cached


class _Lease:
    """A buffer set held by one forward pass; handed back to its pool when this object dies."""

    def __init__(self, buffers: _BufferSet, pool: list[_BufferSet]) -> None:
        self.buffers = buffers
        self.consumed = False
        weakref.finalize(self, pool.append, buffers)


class _FusedCritic(torch.autograd.Function):
    r"""Forward and backward of the critic ensemble by hand (see :class:`CriticEnsemble`).

    Forward, with :math:`R = BM` rows: :math:`h_1 = \mathrm{relu}(s W_s + b + a W_a)`,
    :math:`h_{j+1} = \mathrm{relu}(h_j W_j + b_j)`, :math:`q = h_L w + b`. Backward: with
    :math:`G_L = (\partial q\, w^\top) \odot [h_L > 0]` and
    :math:`G_j = (G_{j+1} W_j^\top) \odot [h_j > 0]`, :math:`\partial W_j = h_j^\top G_{j+1}`,
    :math:`\partial b_j = \sum_r G_{j+1}`, :math:`\partial W_a = a^\top G_1`,
    :math:`\partial W_s = s^\top \sum_m G_1`, :math:`\partial a = \sum_k G_1 W_a^\top`.

    The matrix products :math:`h_j W_j`, :math:`h_j^\top G_{j+1}` and :math:`G_{j+1} W_j^\top`
    are PyTorch's; the steps between them run in the one-pass kernels of
    :mod:`neurorl.offline.kernels`. Each :math:`G_j` is written into a buffer whose activations
    are no longer needed (one spare buffer holds :math:`G_L`), so the backward pass allocates
    only the weight gradients.
    """

    @staticmethod
    def forward(
        ctx: Any, obs: Tensor, acts: Tensor, workspace: _Workspace, *params: Tensor
    ) -> Tensor:
        q, lease = _fused_forward(obs, acts, workspace, params)
        ctx.save_for_backward(obs, acts, *params)
        ctx.lease = lease
        return q

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx: Any, grad_q: Tensor) -> tuple[Tensor | None, ...]:
        obs, acts, *params = ctx.saved_tensors
        needs = ctx.needs_input_grad
        grad_obs, grad_acts, grads = _fused_backward(
            CriticPass(obs, acts, params, ctx.lease, single=False),
            grad_q,
            weight_grads=any(needs[3:]),
            input_grads=(needs[0], needs[1]),
        )
        param_grads = (g if need else None for g, need in zip(grads, needs[3:], strict=True))
        return (grad_obs, grad_acts, None, *param_grads)


class CriticPass(NamedTuple):
    """What :meth:`CriticEnsemble.forward_pass` keeps for :meth:`CriticEnsemble.backward_pass`."""

    obs: Tensor
    """``(B, d_s)`` states."""
    acts: Tensor
    """``(B, M, d_a)`` actions."""
    params: Sequence[Tensor]
    """The evaluated critics' parameters (``member_parameters`` order)."""
    lease: _Lease
    """The activation buffers; they return to the pool when the pass is dropped."""
    single: bool
    """One action per state (the Q-values were returned as ``(K, B)``)."""


def _fused_backward(
    cached: CriticPass, grad_q: Tensor, weight_grads: bool, input_grads: tuple[bool, bool]
) -> tuple[Tensor | None, Tensor | None, list[Tensor | None]]:
    """``(d obs, d acts, parameter gradients)`` of a fused pass, by hand (:class:`_FusedCritic`).

    The activations are overwritten by the gradients, so a pass is differentiated once. Weight
    gradients are computed only when ``weight_grads``; the inputs' only where ``input_grads``
    says so.
    """
    obs, acts, params, lease = cached.obs, cached.acts, cached.params, cached.lease
    if lease.consumed:
        raise RuntimeError(
            "the fused critic's backward pass overwrites its activations and runs once; "
            "retain_graph=True is not supported (use CriticEnsemble.autograd_forward)"
        )
    lease.consumed = True
    w_state, w_out = params[0], params[-2]
    k, rows, dtype = w_state.shape[0], acts.shape[0] * acts.shape[1], w_state.dtype
    widths = _widths(params)
    n_hidden = len(widths)
    buffers = lease.buffers
    hidden = [buffers.view(j, w) for j, w in enumerate(widths)]
    grads: list[Tensor | None] = [None] * len(params)
    grad_q = grad_q.reshape(k, rows).contiguous()
    # output head and last ReLU: G_L, dw_out and the last hidden bias gradient, one pass
    grad_index, free_index = n_hidden, n_hidden - 1  # G_L in the spare; h_L's buffer is free
    grad_h = buffers.view(grad_index, widths[-1])
    grad_w_out = torch.empty((k, widths[-1]), dtype=dtype)
    grad_bias = torch.empty((k, widths[-1]), dtype=dtype)
    kernels.head_backward(
        hidden[-1][1], _np(grad_q), _np(w_out[..., 0]), grad_h[1], _np(grad_w_out), _np(grad_bias)
    )
    if weight_grads:
        grads[-2], grads[-1] = grad_w_out.unsqueeze(2), grad_q.sum(1).view(k, 1, 1)
        grads[_bias_index(n_hidden)] = grad_bias.unsqueeze(1)
    for j in reversed(range(1, n_hidden)):  # from G_{j+1} to G_j
        if weight_grads:
            grads[2 * j + 1] = torch.bmm(hidden[j - 1][0].transpose(1, 2), grad_h[0])
        back = buffers.view(free_index, widths[j - 1])
        torch.bmm(grad_h[0], params[2 * j + 1].transpose(1, 2), out=back[0])
        if j > 1:
            bias_grad = torch.empty((k, widths[j - 1]), dtype=dtype)
            kernels.mask_backward(back[1], hidden[j - 1][1], _np(bias_grad))
            if weight_grads:
                grads[_bias_index(j)] = bias_grad.unsqueeze(1)
        grad_index, free_index, grad_h = free_index, grad_index, back
    # G_1 (unmasked unless the head kernel already masked it: one hidden layer)
    grad_obs, grad_acts, first = _input_layer_backward(
        grad_h, hidden[0], obs, acts, params, n_hidden > 1, weight_grads, input_grads
    )
    if first is not None:
        grads[0], grads[1], grads[2] = first
    return grad_obs, grad_acts, grads


def _input_layer_backward(
    grad: tuple[Tensor, Any],
    hidden: tuple[Tensor, Any],
    obs: Tensor,
    acts: Tensor,
    params: Sequence[Tensor],
    apply_mask: bool,
    weight_grads: bool,
    input_grads: tuple[bool, bool],
) -> tuple[Tensor | None, Tensor | None, tuple[Tensor, Tensor, Tensor] | None]:
    """Backward through the first layer: ``(d obs, d acts, (dW_s, dW_a, db_1) or None)``.

    With ``M`` actions per state the numba kernel masks and sums over each state's actions;
    with one action per state the state and action parts are one product each.
    """
    w_state, w_action = params[0], params[1]
    (k, _, width), dtype = grad[0].shape, grad[0].dtype
    batch, n_actions = acts.shape[0], acts.shape[1]
    first: tuple[Tensor, Tensor, Tensor] | None = None
    if n_actions == 1:
        if apply_mask:
            torch.ops.aten.threshold_backward.grad_input(grad[0], hidden[0], 0, grad_input=grad[0])
        per_state = grad[0]
        if weight_grads:
            action_rows = acts.view(1, batch, -1).expand(k, -1, -1)
            grad_w_action = torch.bmm(action_rows.transpose(1, 2), per_state)
    else:
        per_state = torch.empty((k, batch, width), dtype=dtype)
        grad_w_action = torch.empty_like(w_action)
        kernels.first_layer_backward(
            grad[1], hidden[1], _np(acts), apply_mask, _np(per_state), _np(grad_w_action)
        )
    if weight_grads:
        grad_w_state = torch.bmm(obs.unsqueeze(0).expand(k, -1, -1).transpose(1, 2), per_state)
        first = (grad_w_state, grad_w_action, per_state.sum(1, keepdim=True))
    grad_obs = torch.bmm(per_state, w_state.transpose(1, 2)).sum(0) if input_grads[0] else None
    grad_acts = None
    if input_grads[1]:
        grad_acts = torch.bmm(grad[0], w_action.transpose(1, 2)).sum(0).view(acts.shape)
    return grad_obs, grad_acts, first


def _fused_forward(
    obs: Tensor, acts: Tensor, workspace: _Workspace, params: Sequence[Tensor]
) -> tuple[Tensor, _Lease]:
    """``(K, B, M)`` Q-values and the lease holding the activations (see :class:`_FusedCritic`)."""
    w_state, w_action, b_in, *layers = params
    k, batch, n_actions = w_state.shape[0], acts.shape[0], acts.shape[1]
    rows = batch * n_actions
    widths = _widths(params)
    lease = workspace.lease(k, rows, widths, w_state.dtype)
    hidden = [lease.buffers.view(j, w) for j, w in enumerate(widths)]
    if n_actions == 1:  # s W_s + b + a W_a: two products, no [s, a] copy
        first = hidden[0][0]
        torch.baddbmm(b_in, obs.unsqueeze(0).expand(k, -1, -1), w_state, out=first)
        action_rows = acts.view(1, batch, -1).expand(k, -1, -1)
        torch.baddbmm(first, action_rows, w_action, out=first).relu_()
    else:  # the state part once per state, shared by its M actions
        state_part = torch.baddbmm(b_in, obs.unsqueeze(0).expand(k, -1, -1), w_state)
        kernels.first_layer(_np(state_part), _np(acts), _np(w_action), hidden[0][1])
    w_out, b_out = layers[-2], layers[-1]
    q = torch.empty((k, rows), dtype=w_state.dtype)
    for j in range(1, len(widths)):  # h_{j+1} = relu(h_j W_j + b_j)
        weight, bias = layers[2 * j - 2], layers[2 * j - 1]
        torch.bmm(hidden[j - 1][0], weight, out=hidden[j][0])
        if j < len(widths) - 1:
            kernels.bias_relu(hidden[j][1], _np(bias[:, 0]))
        else:  # the last hidden layer and the output head in one pass
            kernels.bias_relu_head(
                hidden[j][1], _np(bias[:, 0]), _np(w_out[..., 0]), _np(b_out[:, 0, 0]), _np(q)
            )
    if len(widths) == 1:
        q = torch.baddbmm(b_out, hidden[0][0], w_out)[..., 0]
    return q.view(k, batch, n_actions), lease


def _np(tensor: Tensor) -> Any:
    """Zero-copy numpy view of a CPU tensor for the compiled kernels."""
    return tensor.detach().numpy()


def _bias_index(layer: int) -> int:
    """Position in ``member_parameters`` of the bias that produces hidden layer ``layer`` (1-based)."""
    return 2 if layer == 1 else 2 * layer


def _widths(params: Sequence[Tensor]) -> list[int]:
    """Hidden widths of a critic from its parameter list (see ``member_parameters``)."""
    return [params[0].shape[2], *(w.shape[2] for w in params[3:-2:2])]


class DeterministicActor(nn.Module):
    r"""TD3 actor :math:`\pi(s) = \tanh(f(s))` with actions in [-1, 1] (Fujimoto & Gu 2021)."""

    def __init__(
        self, obs_dim: int, action_dim: int, hidden: Sequence[int], generator: torch.Generator
    ) -> None:
        super().__init__()
        self.body = make_mlp(obs_dim, hidden, action_dim, generator)

    def forward(self, obs: Tensor) -> Tensor:
        """``(B, d_s) -> (B, d_a)`` actions in [-1, 1]."""
        return torch.tanh(self.body(obs))

    def forward_pass(self, obs: Tensor) -> tuple[Tensor, ActorPass]:
        r""":meth:`forward` outside autograd, and what :meth:`backward_pass` needs.

        Same arithmetic as :meth:`forward`; the output layer is evaluated as
        :math:`(W x^\top + b)^\top`: MKL computes a product with few rows (here ``d_a``) about
        twice as fast as the same product with few columns (:math:`x W^\top`). The returned
        actions are a ``(B, d_a)`` view of a ``(d_a, B)`` tensor.
        """
        layers = self._linear_layers()
        x = obs.detach()
        inputs = [x]
        for layer in layers[:-1]:
            x = torch.addmm(layer.bias.detach(), x, layer.weight.detach().t()).relu_()
            inputs.append(x)
        last = layers[-1]
        out_t = torch.addmm(last.bias.detach().unsqueeze(1), last.weight.detach(), x.t()).tanh_()
        return out_t.t(), ActorPass(inputs, out_t)

    def backward_pass(self, cached: ActorPass, grad_actions: Tensor) -> list[Tensor]:
        r"""Gradients of :math:`\langle \partial L/\partial\pi, \pi \rangle` in the weights.

        Backward through ``tanh`` (:math:`1 - \pi^2`), the linear layers and the ReLU masks
        (one-pass kernel with the bias gradient, as in the critic). Returns the gradients in
        ``parameters()`` order; ``cached`` is only read.
        """
        layers = self._linear_layers()
        grad_t = grad_actions.t() * (1.0 - cached.output_t.square())  # (d_a, B)
        pairs = [(torch.mm(grad_t, cached.inputs[-1]), grad_t.sum(1))]  # output layer first
        grad = torch.mm(grad_t.t(), layers[-1].weight.detach())  # (B, H_L)
        for index in reversed(range(len(layers) - 1)):
            hidden, below = cached.inputs[index + 1], cached.inputs[index]
            grad_bias = torch.empty(hidden.shape[1], dtype=hidden.dtype)
            kernels.mask_backward(
                _np(grad.unsqueeze(0)), _np(hidden.unsqueeze(0)), _np(grad_bias.unsqueeze(0))
            )
            # dW = G^T x computed as (x^T G)^T: few rows when x is narrow (the states)
            pairs.append((torch.mm(below.t(), grad).t().contiguous(), grad_bias))
            if index > 0:
                grad = torch.mm(grad, layers[index].weight.detach())
        return [g for pair in reversed(pairs) for g in pair]

    def _linear_layers(self) -> list[nn.Linear]:
        return [m for m in self.body if isinstance(m, nn.Linear)]


class ActorPass(NamedTuple):
    """What :meth:`DeterministicActor.forward_pass` keeps for its backward pass."""

    inputs: list[Tensor]
    """The input of every linear layer: the states, then each hidden layer's activations."""
    output_t: Tensor
    """``(d_a, B)`` actions (transposed)."""


class PolicySample(NamedTuple):
    """Actions drawn from a tanh-Gaussian policy and their log-densities."""

    actions: Tensor  # (B, N, d_a) in (-1, 1)
    log_prob: Tensor  # (B, N)  log pi(a|s), including the tanh Jacobian


class TanhGaussianActor(nn.Module):
    r"""SAC actor: :math:`u \sim \mathcal N(\mu(s), \sigma(s)^2)`, :math:`a = \tanh(u)`.

    The density includes the tanh change of variables,
    :math:`\log\pi(a|s) = \sum_i \log\mathcal N(u_i) - \log(1 - \tanh^2 u_i)`, with the exact
    identity :math:`\log(1-\tanh^2 u) = 2(\log 2 - u - \mathrm{softplus}(-2u))` in place of the
    report's ``log(1 - a^2 + 1e-6)`` (App. A.4; same value, no epsilon bias near |a| = 1).
    One squash only: :math:`\mu` is not passed through tanh before sampling (the report's listing
    squashes twice, spec §3). :math:`\log\sigma` is clamped to [-20, 2].
    """

    def __init__(
        self, obs_dim: int, action_dim: int, hidden: Sequence[int], generator: torch.Generator
    ) -> None:
        super().__init__()
        self.action_dim = action_dim
        self.body = make_mlp(obs_dim, hidden, 2 * action_dim, generator)

    def distribution(self, obs: Tensor) -> tuple[Tensor, Tensor]:
        """``(mean, log_std)`` of the pre-squash Gaussian, each ``(B, d_a)``."""
        mean, log_std = self.body(obs).chunk(2, dim=-1)
        return mean, log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)

    def forward(self, obs: Tensor) -> Tensor:
        r"""Deterministic action :math:`\tanh(\mu(s))`, ``(B, d_a)``."""
        return torch.tanh(self.distribution(obs)[0])

    def sample(self, obs: Tensor, n_samples: int, generator: torch.Generator) -> PolicySample:
        """Reparameterised draws ``(B, N, d_a)`` with their log-densities ``(B, N)``."""
        mean, log_std = self.distribution(obs)
        noise = torch.randn(
            (obs.shape[0], n_samples, self.action_dim), generator=generator, dtype=mean.dtype
        )
        return squash(mean.unsqueeze(1), log_std.unsqueeze(1), noise)

    def log_prob(self, obs: Tensor, actions: Tensor) -> Tensor:
        r""":math:`\log\pi(a|s)` of given actions ``(B, d_a)`` in (-1, 1); returns ``(B,)``."""
        mean, log_std = self.distribution(obs)
        clipped = actions.clamp(-1.0 + 1e-6, 1.0 - 1e-6)
        pre = torch.atanh(clipped)
        return gaussian_log_prob(pre, mean, log_std).sum(-1) - log_tanh_jacobian(pre).sum(-1)


def gaussian_log_prob(x: Tensor, mean: Tensor, log_std: Tensor) -> Tensor:
    r"""Element-wise :math:`\log\mathcal N(x; \mu, \sigma^2)`."""
    return -0.5 * ((x - mean) / log_std.exp()) ** 2 - log_std - 0.5 * math.log(2 * math.pi)


def log_tanh_jacobian(pre: Tensor) -> Tensor:
    r""":math:`\log(1 - \tanh^2 u) = 2(\log 2 - u - \mathrm{softplus}(-2u))`, element-wise."""
    return 2.0 * (math.log(2.0) - pre - F.softplus(-2.0 * pre))


def squash(mean: Tensor, log_std: Tensor, noise: Tensor) -> PolicySample:
    r"""Tanh-squash :math:`u = \mu + \sigma\xi` and return actions with log-densities."""
    pre = mean + log_std.exp() * noise
    log_prob = (-0.5 * noise**2 - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)
    return PolicySample(torch.tanh(pre), log_prob - log_tanh_jacobian(pre).sum(-1))


@torch.no_grad()
def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    r"""Polyak averaging :math:`\theta' \leftarrow \tau\theta + (1-\tau)\theta'` (the only copy)."""
    targets: list[Tensor] = list(target.parameters())
    sources: list[Tensor] = list(source.parameters())
    if len(targets) != len(sources):
        raise ValueError(f"target has {len(targets)} parameters, source {len(sources)}")
    torch._foreach_lerp_(targets, sources, tau)  # one call for all tensors


def backward(loss: Tensor, inputs: Sequence[Tensor] | None = None) -> None:
    """``loss.backward()``, accumulating only into ``inputs`` when given (typed wrapper)."""
    torch.autograd.backward(loss, inputs=None if inputs is None else list(inputs))
