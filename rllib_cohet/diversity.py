r"""System Neural Diversity (SND): how different the agents' policies behave.

Bettini, Shankar, Prorok, "System Neural Diversity: Measuring Behavioral Heterogeneity in
Multi-Agent Learning", JMLR 2025 (arXiv 2305.02128). SND is the mean, over the
:math:`n(n-1)/2` agent pairs :math:`i < j` and over a set :math:`B` of observation samples,
of the 2-Wasserstein distance between the agents' action distributions on the same sample:

.. math::
    \mathrm{SND} = \frac{2}{n(n-1)} \sum_{i<j} \frac{1}{|B|} \sum_{b \in B}
        W_2\big(\pi_i(b), \pi_j(b)\big),

which for diagonal Gaussians :math:`\mathcal{N}(\mu, \mathrm{diag}(\sigma^2))` has the closed
form :math:`W_2 = \sqrt{\|\mu_i - \mu_j\|^2 + \|\sigma_i - \sigma_j\|^2}`. Identical policies
give exactly 0; SND grows with any difference in behaviour, whatever the parameters.

**The samples B for GNN policies (HetGPPO, CoHet).** An agent's action depends on the
messages it receives, so "agent i's policy on observation b" needs a rule. We use: states
from the team's own rollouts; at each state, every agent's policy :math:`i` is evaluated in
the place of each agent :math:`k` -- with agent k's node features :math:`x_k` and the messages
k really received (the senders' own embeddings :math:`z_j = \omega_j(x_j)` and edge features
:math:`e_{kj}`), only the receiving module swapped (:math:`\omega_i, \psi_i, \phi_i` and the
decoder :math:`\Omega_i`). So ``B`` = states x positions k, and the ``[B, n, A]`` inputs
below hold, at sample ``(state, k)``, every policy i's action mean and std there.

:func:`hetgppo_action_samples` builds them from a HetGPPO (or fair IPPO) MultiRLModule.
Pure torch (no Ray).
"""

from __future__ import annotations

from typing import Any

import torch

from rllib_cohet.nn import StackedMLP, build_comm_graph


def wasserstein_gaussian(mean_a: torch.Tensor, std_a: torch.Tensor, mean_b: torch.Tensor,
                         std_b: torch.Tensor) -> torch.Tensor:
    r"""2-Wasserstein distance between diagonal Gaussians (last dim: action dimensions).

    :math:`W_2(\mathcal{N}(\mu_a, \sigma_a^2), \mathcal{N}(\mu_b, \sigma_b^2)) =
    \sqrt{\sum_d (\mu_{a,d} - \mu_{b,d})^2 + (\sigma_{a,d} - \sigma_{b,d})^2}`
    (Bettini et al., JMLR 2025, the distance of SND between Gaussian policies).

    Args:
        mean_a: ``[..., A]`` means of the first distributions.
        std_a: ``[..., A]`` standard deviations (>= 0) of the first.
        mean_b: ``[..., A]`` means of the second.
        std_b: ``[..., A]`` standard deviations of the second.

    Returns:
        ``[...]``: the distances; the leading dims broadcast.

    Raises:
        ValueError: Shapes that do not broadcast, or a 0-d input (no action dimension).
    """
    shapes = [tuple(t.shape) for t in (mean_a, std_a, mean_b, std_b)]
    if any(len(s) == 0 for s in shapes):
        raise ValueError(f"wasserstein_gaussian needs [..., A] inputs, got shapes {shapes} "
                         "(mean_a, std_a, mean_b, std_b)")
    try:
        torch.broadcast_shapes(*shapes)
    except RuntimeError:
        raise ValueError(f"wasserstein_gaussian: shapes {shapes} (mean_a, std_a, mean_b, "
                         "std_b) do not broadcast") from None
    return torch.sqrt(((mean_a - mean_b) ** 2 + (std_a - std_b) ** 2).sum(-1))


def _check(mean: torch.Tensor, std: torch.Tensor) -> None:
    if mean.dim() != 3 or tuple(mean.shape) != tuple(std.shape) or 0 in mean.shape:
        raise ValueError(f"SND needs mean and std of one shape [B, n, A] (B samples, n agents, "
                         f"A action dims, all >= 1), got mean {tuple(mean.shape)} and std "
                         f"{tuple(std.shape)}")


def snd_matrix(mean: torch.Tensor, std: torch.Tensor) -> torch.Tensor:
    """``[n, n]``: entry ``(i, j)`` is the mean over the B samples of ``W_2(pi_i, pi_j)``.

    Symmetric, zero on the diagonal; the mean of its entries above the diagonal is
    :func:`system_neural_diversity`.

    Args:
        mean: ``[B, n, A]``, agent i's action mean on sample b.
        std: ``[B, n, A]``, its standard deviation.

    Raises:
        ValueError: ``mean`` and ``std`` not of one shape ``[B, n, A]``.
    """
    _check(mean, std)
    w = wasserstein_gaussian(mean[:, :, None], std[:, :, None], mean[:, None], std[:, None])
    return w.mean(0)  # [B, n, n] -> [n, n]


def system_neural_diversity(mean: torch.Tensor, std: torch.Tensor) -> torch.Tensor:
    """SND (Bettini et al., JMLR 2025): mean over pairs ``i < j`` and samples of ``W_2``.

    Args:
        mean: ``[B, n, A]``, agent i's action mean on sample b (see the module docstring for
            how the samples are made for GNN policies).
        std: ``[B, n, A]``, its standard deviation.

    Returns:
        A 0-d tensor; 0 for one agent (no pair).

    Raises:
        ValueError: ``mean`` and ``std`` not of one shape ``[B, n, A]``.
    """
    _check(mean, std)
    n = mean.shape[1]
    if n == 1:
        return mean.new_zeros(())
    i, j = torch.triu_indices(n, n, offset=1, device=mean.device)
    return wasserstein_gaussian(mean[:, i], std[:, i], mean[:, j], std[:, j]).mean()


def hetgppo_action_samples(module: Any, obs: torch.Tensor
                           ) -> tuple[torch.Tensor, torch.Tensor]:
    r"""Every agent's policy in every agent's place: the ``[B * n, n, A]`` mean and std of SND.

    The swap rule of the module docstring, batched: sample ``(b, k)`` (row ``b * n + k``) is
    state b with agent k's node features :math:`x_k`; column i is policy i there:
    :math:`h = \psi_i(\omega_i(x_k)) + \sum_{j \in \mathcal{N}_k} \phi_i(z_j \| e_{kj})`
    (Eq. 1 with k's real neighbourhood and the real messages :math:`z_j = \omega_j(x_j)`,
    only the receiver's networks swapped), then :math:`\Omega_i(h)` gives the diagonal
    Gaussian's mean and ``exp(log_std)``. Column ``i`` of row ``b * n + i`` is agent i's own
    action distribution in the team's joint forward.

    Args:
        module: A :class:`~rllib_cohet.rl_modules.HetGPPOMultiRLModule` (or the fair IPPO's
            subclass: no messages, so each policy sees only :math:`x_k`).
        obs: ``[B, n, S]``: the agents' observations at B states of the team's rollouts, in
            ``module.agent_ids`` order.

    Returns:
        ``(mean, std)``, each ``[B * n, n, A]``: the input of :func:`system_neural_diversity`.
    """
    ids = list(module.agent_ids)
    n = len(ids)
    if obs.dim() != 3 or obs.shape[1] != n:
        raise ValueError(f"obs must be [B, n={n}, S] (agents {ids}), got {tuple(obs.shape)}")
    trunks = [module[aid].trunk("policy") for aid in ids]
    omega = StackedMLP.from_mlps([t.omega for t in trunks])
    psi = StackedMLP.from_mlps([t.psi for t in trunks])
    pi = StackedMLP.from_mlps([module[aid].pi for aid in ids])
    b = obs.shape[0]
    x = module.layout.features(obs, keep_velocity=module.node_velocity)  # [B, n, X]
    x_k = x.reshape(b * n, 1, x.shape[-1]).expand(b * n, n, x.shape[-1])  # row (b, k), col i
    h = psi(omega(x_k))  # psi_i(omega_i(x_k))
    if trunks[0].phi is not None:
        phi = StackedMLP.from_mlps([t.phi for t in trunks])
        z = omega(x).reshape(b * n, -1)  # z_j = omega_j(x_j): the messages really sent
        (src, dst), e = build_comm_graph(module.layout.position(obs),
                                         module.layout.velocity(obs), module.comm_radius,
                                         module.conv.edge_distance)
        m = torch.cat([z[src], e], dim=-1)  # z_j || e_kj for every edge j -> k
        h = h.index_add(0, dst, phi(m.unsqueeze(1).expand(-1, n, -1)))  # sum_j phi_i(...)
    mean, log_std = pi(h).chunk(2, dim=-1)
    return mean, log_std.exp()
