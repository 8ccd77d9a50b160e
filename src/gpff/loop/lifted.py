"""Exact, vectorised simulation of a discrete state-space system by block lifting.

Why by hand: ``scipy.signal.dlsim`` (used by ``control.forced_response``) runs
a per-sample Python loop (≈ 0.4–0.6 s for 10⁵ samples) and simulates one input
signal at a time; ``scipy.signal.lfilter`` is fast but needs transfer-function
polynomials, which are numerically wrong for lightly damped high-order systems.
Neither library offers a fast *state-space* simulator, so it is written here.

The scheme
----------
For ``x[k+1] = A x[k] + B u[k]``, ``y[k] = C x[k] + D u[k]`` and a block of L
samples starting at sample ``bL`` with state ``x_b``, unrolling the recursion
gives, for ``i = 0 … L-1``::

    y[bL+i]  = C A^i x_b + D u[bL+i] + Σ_{j<i} C A^(i-1-j) B u[bL+j]
    x_(b+1)  = A^L x_b   + Σ_{j<L} A^(L-1-j) B u[bL+j]

i.e. ``y_b = O x_b + T u_b`` and ``x_(b+1) = A^L x_b + Γ u_b`` with the
observability matrix ``O`` (Lp, n), the block lower-triangular Toeplitz matrix of
Markov parameters ``T`` (Lp, Lm) and ``Γ = [A^(L-1)B … AB B]`` (n, Lm).

Exactness: this is the *same* linear recursion, merely re-associated — every
output is the identical finite sum of the identical products, grouped
differently. There is no truncation or approximation (unlike FFT convolution
of a truncated impulse response); rounding errors are of the order of those of
the sequential recursion (powers of A up to L, each computed by repeated
multiplication — never by eigendecomposition, as A may be defective).

Speed: the products ``T u_b`` and ``Γ u_b`` for all blocks and all input columns
are single large matrix products. The inter-block recursion
``x_(b+1) = A^L x_b + Γ u_b`` is itself a linear recursion; rather than a
Python loop over the N/L blocks (≈ 2 µs per step, which forces long blocks and
hence costly Toeplitz products) it is solved by a prefix scan (Hillis–Steele):
after the step with offset s, every block holds the sum of its 2s most recent
terms ``A^(L·j) Γ u_(b-j)``, so ⌈log₂(N/L)⌉ steps — a short Python loop, each
step one matrix product over all blocks and columns with ``(A^L)^s`` obtained
by repeated squaring — give all block-start states. That is again the same
finite sum, re-associated. The block length balances the Toeplitz work per
sample against the scan work per block; see :func:`choose_block_length`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["LiftedSystem", "lift", "choose_block_length", "simulate_lifted"]

Array = NDArray[np.float64]

_BLOCK_LENGTHS = tuple(2**i for i in range(3, 11))  # candidate L: 8 … 1024

#: Cost of one multiply-add of the block scan relative to one of the Toeplitz product, for at least
#: :data:`LARGE_SIGNALS` samples × columns; 1 below (:func:`choose_block_length`).
SCAN_COST = 4.0

#: Samples × columns from which :data:`SCAN_COST` applies: 2¹⁸ (e.g. 10 columns of 26,215 samples).
LARGE_SIGNALS = 2**18


@dataclass(frozen=True)
class LiftedSystem:
    """Block-lifted form of a discrete state-space system for one block length.

    Attributes
    ----------
    block_length
        Samples per block, L.
    observability
        ``O = [C; CA; …; CA^(L-1)]``, shape (L·p, n).
    toeplitz
        Block lower-triangular Toeplitz matrix of the Markov parameters
        ``D, CB, CAB, …``, shape (L·p, L·m).
    transition
        ``A^L``, shape (n, n).
    input_to_state
        ``Γ = [A^(L-1)B, …, AB, B]``, shape (n, L·m).
    """

    block_length: int
    observability: Array
    toeplitz: Array
    transition: Array
    input_to_state: Array

    @property
    def n_states(self) -> int:
        """Number of states n."""
        return int(self.transition.shape[0])

    @property
    def n_inputs(self) -> int:
        """Number of inputs m."""
        return int(self.toeplitz.shape[1] // self.block_length)

    @property
    def n_outputs(self) -> int:
        """Number of outputs p."""
        return int(self.toeplitz.shape[0] // self.block_length)


def lift(a: Array, b: Array, c: Array, d: Array, block_length: int) -> LiftedSystem:
    """Precompute the lifted matrices of ``(A, B, C, D)`` for blocks of L samples.

    Parameters
    ----------
    a, b, c, d
        Discrete state-space matrices, shapes (n, n), (n, m), (p, n), (p, m).
    block_length
        Samples per block L >= 1.

    Returns
    -------
    LiftedSystem
        ``O`` (L·p, n), ``T`` (L·p, L·m), ``A^L`` (n, n), ``Γ`` (n, L·m).
    """
    a, b, c, d = (np.asarray(x, dtype=float) for x in (a, b, c, d))
    n, m, p = a.shape[0], b.shape[1], c.shape[0]
    length = int(block_length)
    if length < 1:
        raise ValueError(f"block_length must be >= 1, got {block_length}")
    # Powers by repeated multiplication: rows C A^k, columns A^k B, and A^L.
    obs = np.empty((length, p, n))
    ctr = np.empty((length, n, m))
    obs[0], ctr[0] = c, b
    for k in range(1, length):
        obs[k] = obs[k - 1] @ a
        ctr[k] = a @ ctr[k - 1]
    power = np.eye(n)
    for _ in range(length):
        power = power @ a
    # Markov parameters h[0] = D, h[k] = C A^(k-1) B, plus one zero block for i < j.
    markov = np.zeros((length + 1, p, m))
    markov[0] = d
    markov[1:length] = obs[: length - 1] @ b
    lag = np.subtract.outer(np.arange(length), np.arange(length))
    lag[lag < 0] = length
    toeplitz = markov[lag].transpose(0, 2, 1, 3).reshape(length * p, length * m)
    input_to_state = ctr[::-1].transpose(1, 0, 2).reshape(n, length * m)
    return LiftedSystem(length, obs.reshape(length * p, n), toeplitz, power, input_to_state)


def choose_block_length(n_samples: int, n_states: int, n_inputs: int, n_outputs: int, n_columns: int = 1) -> int:
    """Block length L minimising the (weighted) multiply-add count of :func:`simulate_lifted`.

    Per input column, the work that depends on L is ``N_pad·L·p·m`` for the
    Toeplitz products (``N_pad = ⌈N/L⌉·L``, padding included) plus
    ``⌈N/L⌉·n²·⌈log₂⌈N/L⌉⌉`` for the scan over blocks; the rest
    (``N·n·(p + m)``) does not depend on L. The minimum over the powers of
    two 8 … 1024 is taken (powers of two keep the number of cached lifts
    small). Roughly ``L ≈ n·sqrt(w·log₂(N/L) / (p·m))`` with the scan's
    weight w: 32 for a 12-state SISO filter at N = 10⁵, 16 for the same loop
    with 2 inputs and 3 outputs.

    For many long signals (``n_columns·N >=`` :data:`LARGE_SIGNALS`) a
    multiply-add of the scan counts w = :data:`SCAN_COST` (4) times one of the
    Toeplitz product: each scan step is a product with the small n×n matrix
    that reads and writes every block state, and once the states no longer
    stay in the cache it runs at a fraction of the rate of the one large
    Toeplitz product (``benchmarks/bench_loop.py``: SG on 10 columns of 10⁵
    samples took 49 ms at the equal-weight choice L = 32, 39 ms at L = 64).
    Smaller problems keep w = 1, so their block length, and hence their
    rounding, is what it always was.

    Parameters
    ----------
    n_samples
        Signal length N.
    n_states, n_inputs, n_outputs
        n, m, p of the system.
    n_columns
        Number of signal columns simulated together, K.

    Returns
    -------
    int
        The block length L.
    """
    n, pm = max(int(n_states), 1), max(int(n_inputs), 1) * max(int(n_outputs), 1)
    n_samples = max(int(n_samples), 1)
    weight = SCAN_COST if max(int(n_columns), 1) * n_samples >= LARGE_SIGNALS else 1.0

    def cost(length: int) -> float:
        n_blocks = -(-n_samples // length)
        steps = math.ceil(math.log2(n_blocks)) if n_blocks > 1 else 0
        return n_blocks * length * length * pm + weight * n_blocks * n * n * steps

    return min(_BLOCK_LENGTHS, key=cost)


def simulate_lifted(lifted: LiftedSystem, inputs: Array) -> Array:
    """Zero-initial-state response of the lifted system to K input signals.

    Parameters
    ----------
    lifted
        Output of :func:`lift`.
    inputs
        Input signals, shape (N, m, K): time, input channel, column.

    Returns
    -------
    numpy.ndarray
        Outputs, shape (N, p, K).
    """
    u = np.asarray(inputs, dtype=float)
    n_samples, m, k = u.shape
    if m != lifted.n_inputs:
        raise ValueError(f"inputs has {m} channels, the system {lifted.n_inputs}")
    length, n, p = lifted.block_length, lifted.n_states, lifted.n_outputs
    n_blocks = -(-n_samples // length)
    # Column-major layout (K, time, channel): every block of every column is one
    # row, so each product below is a single matrix product. Zero padding after
    # the last sample cannot affect earlier outputs (causality).
    padded = np.zeros((k, n_blocks * length, m))
    padded[:, :n_samples] = u.transpose(2, 0, 1)
    blocks = padded.reshape(k * n_blocks, length * m)
    out = blocks @ lifted.toeplitz.T  # T u_b, (K·nb, L·p)
    # states[:, b] = x_b; first x_(b+1) ← Γ u_b, then the scan adds A^(L·j) Γ u_(b-j).
    states = np.zeros((k, n_blocks, n))
    states[:, 1:] = (blocks @ lifted.input_to_state.T).reshape(k, n_blocks, n)[:, :-1]
    power, shift = lifted.transition.T, 1  # right-multiplication by (A^L)^s, transposed
    while shift < n_blocks:
        states[:, shift:] += states[:, :-shift] @ power
        power, shift = power @ power, 2 * shift
    out += states.reshape(k * n_blocks, n) @ lifted.observability.T  # + O x_b
    return out.reshape(k, n_blocks * length, p)[:, :n_samples].transpose(1, 2, 0)
