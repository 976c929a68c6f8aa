#!/usr/bin/env python3
"""Learn a shared policy for a team of two shepherds with the cross-entropy method, then score
it against the team baselines.

The multi-agent environment (``shepherd.gym.multi``): M = 2 shepherds, one target, each
shepherd an agent that sees what the paper's shepherd knows of its target plus the other
shepherd (``obs="paper"``: x_T, y, w_T, ẋ_T, y_other) and shares the team's reward. The policy
is one linear map for both agents (parameter sharing: they differ only in what they see),
u_j = W·[obs_j, 1], clipped to the action bound. Each iteration samples a population of W,
runs every candidate on the same training placements at once in one
ShepherdingParallelVectorEnv (every episode stepped in Rust), and refits the Gaussian to the
best. The result is scored on held-out placements against the farthest-agent baseline in both
team variants (``farthest``: every shepherd chases; ``farthest_assigned``: the targets shared
out), acting through the same environment (same period, bound, reward and episodes).

    python3 examples/python/train_team.py                  # ~85 s on 2 cores
    python3 examples/python/train_team.py --iterations 2 --population 4 --plot ""   # smoke test
"""

import argparse
import time

import numpy as np

from shepherd.gym import multi, policies

M = 2
ROWS = 4 + M - 1  # obs "paper" per agent
FEATURES = 2 * ROWS + 1
# Positions are ~10, forces and velocities ~1: scale them alike so one step size of the
# search suits every weight.
SCALE = np.array([0.1, 0.1, 0.1, 0.1, 1.0, 1.0, 1.0, 1.0] + [0.1, 0.1] * (M - 1))


def features(obs):
    """(n, M, rows, 2) observations → (n, M, FEATURES)."""
    o = np.asarray(obs, dtype=np.float64).reshape(obs.shape[0], obs.shape[1], -1) * SCALE
    return np.concatenate([o, np.ones(o.shape[:2] + (1,))], axis=2)


def episode_returns(env, act):
    """Runs one episode in every slot of `env` and returns each one's team return (the agents
    share it) and whether its target arrived; `act(obs)` gives the (n, M, 2) actions."""
    n = env.num_envs
    obs, _ = env.reset(seed=env.seeds_from)
    total = np.zeros(n)
    done = np.zeros(n, dtype=bool)
    reached = np.zeros(n, dtype=bool)
    while not done.all():
        obs, r, term, trunc, info = env.step(act(obs))
        total += np.where(done, 0.0, r[:, 0])
        reached |= ~done & (info["stop_reason"] == "target_reached")
        done |= term[:, 0] | trunc[:, 0]
    return total, reached


def make_env(n_envs, seeds, args):
    env = multi.ShepherdingParallelVectorEnv(
        n_envs, set={"run.t_max": args.t_max, "scenario.n_sheep": args.sheep,
                     "scenario.n_shepherds": M}, control_period=args.period, obs="paper")
    env.seeds_from = list(seeds)
    return env


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=30)
    ap.add_argument("--population", type=int, default=24)
    ap.add_argument("--elite", type=float, default=0.25, help="fraction kept each iteration")
    ap.add_argument("--train-seeds", type=int, default=8, help="training placements (seeds 100..)")
    ap.add_argument("--test-seeds", type=int, default=20, help="held-out placements (seeds 1..)")
    ap.add_argument("--sheep", type=int, default=10)
    ap.add_argument("--t-max", type=float, default=60.0)
    ap.add_argument("--period", type=float, default=0.05)
    ap.add_argument("--seed", type=int, default=0, help="the search's own random seed")
    ap.add_argument("--plot", default="docs/gym-train-team.png", help="learning-curve PNG ('' for none)")
    args = ap.parse_args()

    rng = np.random.default_rng(args.seed)
    mean = np.zeros((2, FEATURES))
    std = np.full((2, FEATURES), 3.0)
    k, p = args.train_seeds, args.population
    train = make_env(p * k, [100 + s for _ in range(p) for s in range(k)], args)
    n_elite = max(2, int(round(args.elite * p)))
    curve = []
    t0 = time.time()
    for it in range(args.iterations):
        ws = mean + std * rng.standard_normal((p, 2, FEATURES))
        w_env = np.repeat(ws, k, axis=0)  # slot e runs candidate e // k, for both agents

        def act(obs):
            return np.einsum("eaf,emf->ema", w_env, features(obs)).astype(np.float32)

        total, reached = episode_returns(train, act)
        score = total.reshape(p, k).mean(axis=1)
        elite = ws[np.argsort(score)[-n_elite:]]
        mean, std = elite.mean(axis=0), elite.std(axis=0) + 0.05 / (1 + it)
        curve.append((score.mean(), score.max(), reached.reshape(p, k).mean()))
        print(f"iteration {it + 1:2d}: mean return {score.mean():8.2f}, best {score.max():8.2f}, "
              f"reached {100 * reached.mean():5.1f} %  ({time.time() - t0:.1f} s)", flush=True)
    train.close()

    test = make_env(args.test_seeds, range(1, args.test_seeds + 1), args)
    w = mean

    def learnt(obs):
        return np.einsum("af,emf->ema", w, features(obs)).astype(np.float32)

    rows = {"learnt (CEM, shared linear)": learnt, "farthest": policies.farthest(test),
            "farthest_assigned": policies.farthest_assigned(test)}
    scores = {}
    print(f"\nheld-out placements (seeds 1..{args.test_seeds}), M = {M}, N = {args.sheep}, "
          f"t_max = {args.t_max}:")
    for name, act in rows.items():
        total, reached = episode_returns(test, act)
        scores[name] = (total.mean(), reached.mean())
        print(f"  {name:28s} mean return {total.mean():8.2f}   reached {100 * reached.mean():5.1f} %")
    test.close()

    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        c = np.array(curve)
        fig, ax = plt.subplots(figsize=(7, 4.8))
        it = np.arange(1, len(c) + 1)
        ax.plot(it, c[:, 0], label="population mean (training placements)")
        ax.plot(it, c[:, 1], label="best candidate (training placements)")
        for (name, (ret, rate)), style in zip(scores.items(), ("-", "--", ":")):
            ax.axhline(ret, color="grey", linestyle=style, linewidth=1,
                       label=f"{name}, held-out: {ret:.1f} ({100 * rate:.0f} % reached)")
        ax.set_xlabel("CEM iteration")
        ax.set_ylabel("episode return (team reward)")
        ax.set_title(f"Shared linear policy, M = {M} shepherds on obs=\"paper\", N = {args.sheep}, "
                     f"T = {args.period}")
        # Below the axes: the curves fill the plot's corners.
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
        fig.tight_layout()
        fig.savefig(args.plot, dpi=110)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
