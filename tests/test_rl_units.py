"""Known-answer tests of the RL pieces: eqs. (2), (3), (5), the replay buffer, noise, SAC's
log-density, config checks.
"""

import copy
import math

import gymnasium as gym
import numpy as np
import pytest
import torch

from gddpg.rl import (
    DDPG,
    DDPGConfig,
    OrnsteinUhlenbeckNoise,
    ReplayBuffer,
    SACConfig,
    Scaling,
    TD3Config,
    TrainConfig,
    Trainer,
    critic_target,
)
from gddpg.rl.networks import SquashedGaussianActor, soft_update_


def test_critic_target_eq2_bootstraps_unless_terminal():
    rew = torch.tensor([1.0, -2.0, 0.5])
    done = torch.tensor([0.0, 1.0, 0.0])
    next_q = torch.tensor([10.0, 10.0, -4.0])
    y = critic_target(rew, done, next_q, 0.9)
    assert torch.allclose(y, torch.tensor([1.0 + 9.0, -2.0, 0.5 - 3.6]))


def test_a_known_return_bound_clips_only_the_targets_above_it():
    rew = torch.tensor([-0.1, -0.2, -0.3])
    done = torch.tensor([0.0, 0.0, 1.0])
    next_q = torch.tensor([0.5, -1.0, 7.0])  # the first an overestimate: every reward here is <= 0
    y = critic_target(rew, done, next_q, 0.9, upper=0.0)
    assert torch.equal(y, torch.tensor([0.0, -0.2 - 0.9, -0.3]))
    assert torch.equal(critic_target(rew, done, next_q, 0.9), critic_target(rew, done, next_q, 0.9, upper=None))


def _nonpositive_reward_batch():
    """8 transitions with rewards <= 0 and some non-terminal (so a bootstrapped target can exceed 0)."""
    buf = ReplayBuffer(3, 2, 16)
    for i in range(16):
        buf.add(
            np.random.default_rng(i).standard_normal(3),
            np.full(2, 0.1 * i - 0.8),
            -0.01 * i,
            np.full(3, 0.1 * i),
            i % 5 == 4,
        )
    return buf.sample(8)


def test_ddpg_with_a_return_bound_regresses_on_the_clipped_target():
    """An update with ``return_upper_bound=0`` is the unbounded update with eq. (2)'s y clipped at 0, step for step."""

    torch.manual_seed(0)
    agent = DDPG(3, 2, DDPGConfig(hidden_sizes=(16,), gamma=0.9, return_upper_bound=0.0))
    with torch.no_grad():
        agent.critic_target.net[-1].bias.fill_(
            5.0
        )  # a target critic that overestimates: Q' near 5 where every return is <= 0
    batch = _nonpositive_reward_batch()
    ref = copy.deepcopy(agent)
    with torch.no_grad():
        y = (
            batch.rew + 0.9 * (1 - batch.done) * ref.critic_target(batch.next_obs, ref.actor_target(batch.next_obs))
        ).clamp(max=0.0)
    assert torch.any(batch.done == 0) and float(y.max()) == 0.0  # the bound binds
    loss = ((y - ref.critic(batch.obs, batch.act)) ** 2).mean()
    out = agent.update(batch)
    assert math.isclose(out["critic_loss"].item(), loss.item(), rel_tol=1e-6) and out["q_target"].item() <= 0.0


def test_replay_buffer_truncation_bootstraps_termination_does_not():
    buf = ReplayBuffer(2, 1, capacity=8)
    o = np.zeros(2)
    buf.add(o, [0.1], 1.0, o + 1, terminated=False, truncated=False)
    buf.add(o, [0.2], 2.0, o + 2, terminated=False, truncated=True)  # time limit: not terminal
    buf.add(o, [0.3], 3.0, o + 3, terminated=True, truncated=False)  # terminal state
    assert buf.done[:3].tolist() == [0.0, 0.0, 1.0]
    # The truncated transition's next_obs is the true final observation, and its target bootstraps.
    assert buf.next_obs[1].tolist() == [2.0, 2.0]
    y = critic_target(buf.rew[:3], buf.done[:3], torch.full((3,), 5.0), 0.5)
    assert y.tolist() == [1.0 + 2.5, 2.0 + 2.5, 3.0]


class _TinyEnv(gym.Env):
    """1-D env: terminates when the step count reaches ``terminate_at``, else truncates at ``horizon``."""

    observation_space = gym.spaces.Box(-np.inf, np.inf, (1,), np.float64)
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def __init__(self, horizon=4, terminate_at=None):
        self.horizon, self.terminate_at = horizon, terminate_at

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1), {}

    def step(self, action):
        self.t += 1
        term = self.terminate_at is not None and self.t >= self.terminate_at
        return np.array([float(self.t)]), -1.0, term, (not term) and self.t >= self.horizon, {"success": term}


@pytest.mark.parametrize("terminate_at,expected_done", [(None, [0, 0, 0, 0]), (3, [0, 0, 1])])
def test_trainer_stores_done_only_on_termination(terminate_at, expected_done):
    if "gddpg-test/Tiny-v0" not in gym.registry:
        gym.register(id="gddpg-test/Tiny-v0", entry_point=_TinyEnv)
    cfg = DDPGConfig(hidden_sizes=(8,), batch_size=2, learning_starts=100, buffer_size=100)
    tr = Trainer(
        DDPG,
        "gddpg-test/Tiny-v0",
        cfg,
        TrainConfig(rollouts=1, progress=False),
        env_options={"terminate_at": terminate_at},
    )
    row = tr.train()[-1]
    n = len(expected_done)
    assert len(tr.buffer) == n == row["length"]
    assert tr.buffer.done[:n].tolist() == expected_done
    assert tr.buffer.next_obs[:n, 0].tolist() == [1.0, 2.0, 3.0, 4.0][:n]  # last next_obs is the true final one
    assert row["success"] is (terminate_at is not None)


def test_replay_buffer_fifo_and_state_roundtrip():
    buf = ReplayBuffer(1, 1, capacity=3)
    for i in range(5):
        buf.add([i], [0.0], float(i), [i + 1], False)
    assert len(buf) == 3 and sorted(buf.rew.tolist()) == [2.0, 3.0, 4.0]
    other = ReplayBuffer(1, 1, capacity=3)
    other.load_state_dict(buf.state_dict())
    assert torch.equal(other.rew, buf.rew) and other.pos == buf.pos == 2
    with pytest.raises(ValueError, match="buffer_size"):
        ReplayBuffer(1, 1, capacity=4).load_state_dict(buf.state_dict())


def test_soft_update_eq5():
    target, source = [torch.zeros(3), torch.ones(2)], [torch.ones(3), torch.full((2,), 3.0)]
    soft_update_(target, source, 0.25)
    assert torch.allclose(target[0], torch.full((3,), 0.25)) and torch.allclose(target[1], torch.full((2,), 1.5))


def test_ddpg_update_matches_eqs_2_to_5_by_hand():
    torch.manual_seed(0)
    agent = DDPG(3, 2, DDPGConfig(hidden_sizes=(16,), tau=0.1, gamma=0.9))
    buf = ReplayBuffer(3, 2, 16)
    for i in range(16):
        buf.add(
            np.random.default_rng(i).standard_normal(3),
            np.full(2, 0.1 * i - 0.8),
            -float(i),
            np.full(3, 0.1 * i),
            i % 5 == 4,
        )
    batch = buf.sample(8)
    # Expected: same steps written out by hand on copies.

    ref = copy.deepcopy(agent)
    with torch.no_grad():
        y = batch.rew + 0.9 * (1 - batch.done) * ref.critic_target(batch.next_obs, ref.actor_target(batch.next_obs))
    loss = ((y - ref.critic(batch.obs, batch.act)) ** 2).mean()
    ref.critic_opt.zero_grad()
    loss.backward()
    ref.critic_opt.step()
    pi_loss = -ref.critic(batch.obs, ref.actor(batch.obs)).mean()
    ref.actor_opt.zero_grad()
    pi_loss.backward()
    ref.actor_opt.step()
    with torch.no_grad():
        for t, s in zip(
            list(ref.actor_target.parameters()) + list(ref.critic_target.parameters()),
            list(ref.actor.parameters()) + list(ref.critic.parameters()),
            strict=True,
        ):
            t.copy_(0.1 * s + 0.9 * t)
    out = agent.update(batch)
    assert math.isclose(out["critic_loss"].item(), loss.item(), rel_tol=1e-6)
    for name in ("actor", "critic", "actor_target", "critic_target"):
        for p, q in zip(agent.nets[name].parameters(), ref.nets[name].parameters(), strict=True):
            assert torch.allclose(p, q, atol=1e-6), name


def test_lean_adam_is_bit_identical_to_torch_fused_adam_and_checkpoints():
    from gddpg.rl.base import LeanAdam

    torch.manual_seed(0)
    nets = [torch.nn.Sequential(torch.nn.Linear(5, 7), torch.nn.ReLU(), torch.nn.Linear(7, 2)) for _ in range(2)]
    nets[1].load_state_dict(nets[0].state_dict())
    opts = [LeanAdam(nets[0].parameters(), lr=1e-2), torch.optim.Adam(nets[1].parameters(), lr=1e-2, fused=True)]
    g = torch.Generator().manual_seed(1)

    def steps(n):
        for _ in range(n):
            x = torch.randn(16, 5, generator=g)
            for net, opt in zip(nets, opts, strict=True):
                opt.zero_grad()
                net(x).pow(2).mean().backward()
                opt.step()

    steps(30)
    restored = LeanAdam(nets[0].parameters(), lr=1e-2)
    restored.load_state_dict(opts[0].state_dict())  # a resumed run continues with the loaded moments
    opts[0] = restored
    steps(30)
    restored.load_state_dict(copy.deepcopy(opts[1].state_dict()))  # loading into an optimizer that has stepped
    steps(30)
    for p, q in zip(nets[0].parameters(), nets[1].parameters(), strict=True):
        assert torch.equal(p, q)
    assert [int(opts[0].state[p]["step"]) for p in nets[0].parameters()] == [90] * 4


def test_squashed_gaussian_logprob_matches_torch_distributions():
    torch.manual_seed(1)
    actor = SquashedGaussianActor(4, 3, (32,))
    obs = torch.randn(64, 4)
    torch.manual_seed(2)
    act, logp = actor(obs)
    h = actor.trunk(obs)
    dist = torch.distributions.TransformedDistribution(
        torch.distributions.Independent(
            torch.distributions.Normal(actor.mu(h), actor.log_std(h).clamp(-20, 2).exp()), 1
        ),
        [torch.distributions.TanhTransform()],
    )
    ok = act.abs() < 0.999  # away from ±1, where atanh is ill-conditioned
    assert torch.allclose(logp[ok.all(-1)], dist.log_prob(act)[ok.all(-1)], atol=1e-3)
    assert act.abs().max() <= 1.0


def test_ou_noise_is_mean_reverting_and_reproducible():
    n1, n2 = (
        OrnsteinUhlenbeckNoise(2, sigma=0.2, theta=0.15, seed=3),
        OrnsteinUhlenbeckNoise(2, sigma=0.2, theta=0.15, seed=3),
    )
    xs = np.array([n1() for _ in range(20000)])
    assert np.array_equal(xs[:10], np.array([n2() for _ in range(10)]))
    # Stationary std of x <- (1 - θ)x + σ ε is σ / sqrt(1 - (1 - θ)^2) = 0.2 / sqrt(0.2775) ≈ 0.380.
    assert abs(xs[1000:].std() - 0.2 / math.sqrt(1 - 0.85**2)) < 0.03
    assert abs(np.corrcoef(xs[1000:-1, 0], xs[1001:, 0])[0, 1] - 0.85) < 0.02


def test_scaling_maps_bounds():
    sc = Scaling(
        gym.spaces.Box(np.array([-1.0, -8.0, -np.inf]), np.array([1.0, 8.0, np.inf]), dtype=np.float64),
        gym.spaces.Box(-2.0, 2.0, (1,), np.float32),
    )
    assert np.allclose(sc.obs([1.0, -8.0, 5.0]), [1.0, -1.0, 5.0])
    assert (
        np.allclose(sc.action([1.0]), [2.0])
        and np.allclose(sc.action([-3.0]), [-2.0])
        and np.allclose(sc.action([0.25]), [0.5])
    )


@pytest.mark.parametrize(
    "cls,changes,name",
    [
        (DDPGConfig, {"tau": 0.0}, "tau"),
        (DDPGConfig, {"batch_size": 0}, "batch_size"),
        (DDPGConfig, {"noise": "pink"}, "noise"),
        (TD3Config, {"policy_delay": 0}, "policy_delay"),
        (SACConfig, {"reward_scale": -1.0}, "reward_scale"),
        (SACConfig, {"hidden_sizes": ()}, "hidden_sizes"),
        (DDPGConfig, {"gama": 0.9}, "gama"),
        (DDPGConfig, {"return_upper_bound": "zero"}, "return_upper_bound"),
    ],
)
def test_bad_config_raises_value_error_naming_option(cls, changes, name):
    with pytest.raises(ValueError, match=name):
        cls().replace(**changes)


def test_bad_train_config_and_algo():
    from gddpg.algorithms import make_trainer

    with pytest.raises(ValueError, match="eval_episodes"):
        Trainer(DDPG, "Pendulum-v1", train=TrainConfig(eval_episodes=0))
    with pytest.raises(ValueError, match=r"algo must be one of .*ddpg.*sac.*td3.*; got .ppo."):
        make_trainer("ppo", "Pendulum-v1")


@pytest.mark.parametrize(
    "terminate_at,expected",
    [
        (None, [-2.0, -2.0, -2.0, -2.0]),  # truncation only: the MDP never ends, Q = -1 / (1 - γ) = -2 everywhere
        (4, [-1.875, -1.75, -1.5, -1.0]),  # terminal after step 4: Q(t) = -(1 - γ^(4-t)) / (1 - γ)
    ],
)
def test_learned_critic_matches_known_values_with_truncation_vs_termination(terminate_at, expected):
    if "gddpg-test/Tiny-v0" not in gym.registry:
        gym.register(id="gddpg-test/Tiny-v0", entry_point=_TinyEnv)
    cfg = DDPGConfig(
        hidden_sizes=(32,),
        gamma=0.5,
        tau=0.05,
        batch_size=32,
        critic_lr=1e-2,
        learning_starts=0,
        buffer_size=1000,
        noise="gaussian",
        noise_sigma=0.3,
    )
    tr = Trainer(
        DDPG,
        "gddpg-test/Tiny-v0",
        cfg,
        TrainConfig(rollouts=150, eval_every=0, eval_episodes=1, progress=False),
        env_options={"terminate_at": terminate_at},
    )
    tr.train()
    s = torch.tensor([[0.0], [1.0], [2.0], [3.0]])  # the observation is the step count
    with torch.no_grad():
        q = tr.agent.critic(s, tr.agent.actor(s))
    assert torch.allclose(q, torch.tensor(expected), atol=0.15), q


def test_action_bound_scales_the_tanh_actor_and_clips_its_exploration():
    """u = b tanh(MLP(s)): b = 1 is the plain tanh actor bit for bit, b < 1 caps action and noise at ±b."""
    from gddpg.rl import DDPG, DDPGConfig
    from gddpg.rl.networks import DeterministicActor

    torch.manual_seed(0)
    actor = DeterministicActor(5, 3, (8,))
    obs = torch.randn(64, 5) * 100  # saturates tanh
    assert torch.equal(actor(obs), torch.tanh(actor.net(obs)))
    old = {k: v for k, v in actor.state_dict().items() if k != "bound"}  # a checkpoint from before the bound
    fresh = DeterministicActor(5, 3, (8,), bound=0.3)
    fresh.load_state_dict(old)
    assert torch.equal(fresh.bound, torch.ones(3))
    assert torch.equal(fresh(obs), actor(obs))
    narrow = DeterministicActor(5, 3, (8,), bound=0.3)
    actor.load_state_dict(narrow.state_dict())  # a full-range actor takes a checkpoint's narrower range
    assert torch.equal(actor(obs), torch.tanh(narrow.net(obs)) * 0.3)
    agent = DDPG(5, 3, DDPGConfig(hidden_sizes=(8,), action_bound=0.05, noise_sigma=1.0))
    acts = np.array([agent.act(np.full(5, 50.0)) for _ in range(50)])
    assert np.abs(acts).max() == pytest.approx(0.05)  # σ = 1 noise is clipped to the range
    agent.set_action_bound([0.1, 0.2, 1.0])
    with torch.no_grad():  # the target copy too (eq. 2's u_θ̂)
        assert torch.allclose(
            agent.actor_target(obs), torch.tanh(agent.actor_target.net(obs)) * torch.tensor([0.1, 0.2, 1.0])
        )
    with pytest.raises(ValueError, match="action_bound"):
        DDPGConfig(action_bound=0.0).validate()
    with pytest.raises(ValueError, match=r"\(0, 1\]"):
        agent.set_action_bound(1.5)


def test_normalize_critic_action_feeds_the_critic_a_over_b():
    """With normalize_critic_action, Q(s, a) of an actor bounded to b equals the unscaled critic's Q(s, a / b); old
    critics load with scale 1.
    """
    from gddpg.rl import DDPG, DDPGConfig
    from gddpg.rl.networks import QCritic

    torch.manual_seed(0)
    agent = DDPG(5, 3, DDPGConfig(hidden_sizes=(8,), action_bound=0.05, normalize_critic_action=True))
    obs, act = torch.randn(4, 5), (torch.rand(4, 3) * 2 - 1) * 0.05
    plain = QCritic(5, 3, (8,))
    plain.load_state_dict(
        {k: v for k, v in agent.critic.state_dict().items() if k != "action_scale"}
    )  # a checkpoint without the scale
    assert torch.equal(plain.action_scale, torch.ones(3))
    with torch.no_grad():
        assert torch.allclose(agent.critic(obs, act), plain(obs, act / 0.05))
        assert torch.allclose(agent.critic_target(obs, act), plain(obs, act / 0.05))
        plain.load_state_dict(agent.critic.state_dict())  # an unscaled critic takes a checkpoint's scale
        assert torch.equal(plain(obs, act), agent.critic(obs, act))
    unscaled = DDPG(5, 3, DDPGConfig(hidden_sizes=(8,), action_bound=0.05))
    assert torch.equal(unscaled.critic.action_scale, torch.ones(3))  # off by default: the env's action units


def test_warm_up_actions_stay_in_a_bounded_actors_range():
    """learning_starts' uniform actions are drawn in [-b, b], not the env's whole box (a full-torque warm-up throws the
    arm).
    """
    from gddpg.algorithms import make_trainer

    config = DDPGConfig(hidden_sizes=(8,), batch_size=8, action_bound=0.05, learning_starts=10_000)
    trainer = make_trainer(
        "ddpg", "lego-2x2", config, TrainConfig(rollouts=2, eval_every=0, progress=False), {"horizon": 20}, None
    )
    trainer.train()
    acts = trainer.buffer.act[: trainer.env_steps].abs()
    assert trainer.agent.updates == 0  # every step was warm-up
    assert float(acts.max()) <= 0.05 and float(acts.max()) > 0.04


def test_td3_with_a_return_bound_regresses_both_critics_on_the_clipped_target():
    """TD3's clipped double-Q target is clipped at ``return_upper_bound`` too (no smoothing noise, so y is known)."""
    from gddpg.rl import TD3

    torch.manual_seed(0)
    agent = TD3(3, 2, TD3Config(hidden_sizes=(16,), gamma=0.9, target_noise=0.0, return_upper_bound=0.0))
    with torch.no_grad():
        for q in (agent.critic_target.q1, agent.critic_target.q2):
            q.net[-1].bias.fill_(5.0)  # overestimating target critics
    batch = _nonpositive_reward_batch()
    ref = copy.deepcopy(agent)
    with torch.no_grad():
        next_q = torch.minimum(*ref.critic_target(batch.next_obs, ref.actor_target(batch.next_obs)))
        y = (batch.rew + 0.9 * (1 - batch.done) * next_q).clamp(max=0.0)
    assert torch.any(batch.done == 0) and float(y.max()) == 0.0  # the bound binds
    q1, q2 = ref.critic(batch.obs, batch.act)
    loss = ((y - q1) ** 2).mean() + ((y - q2) ** 2).mean()
    out = agent.update(batch)
    assert math.isclose(out["critic_loss"].item(), loss.item(), rel_tol=1e-6) and out["q_target"].item() <= 0.0


@pytest.mark.parametrize("algo", ["ddpg", "td3", "guided-ddpg"])
def test_the_return_bound_defaults_to_the_envs(algo):
    """``return_upper_bound="env"``: 0 on an assembly task (every reward is -cost <= 0), none on an env that declares no
    bound.
    """
    from gddpg.algorithms import make_trainer

    assembly = make_trainer(algo, "lego-2x2", train=TrainConfig(rollouts=0, progress=False))
    assert assembly.config.return_upper_bound == 0.0 and assembly.agent.config.return_upper_bound == 0.0
    if algo != "guided-ddpg":  # guided-DDPG needs the assembly env's fixed horizon
        assert (
            make_trainer(algo, "Pendulum-v1", train=TrainConfig(rollouts=0, progress=False)).config.return_upper_bound
            is None
        )


def test_the_return_bound_option_reads_numbers_none_and_env():
    from gddpg.options import parse_field
    from gddpg.rl.config import field_types

    tp = field_types(DDPGConfig)["return_upper_bound"]
    assert parse_field(tp, "0") == 0.0 and parse_field(tp, "-2.5") == -2.5
    assert parse_field(tp, "none") is None and parse_field(tp, "env") == "env"
    with pytest.raises(ValueError, match="return_upper_bound"):
        DDPGConfig(return_upper_bound="zero").validate()
