#!/usr/bin/env python3
"""Learn a shepherd policy with the cross-entropy method, then score it against the paper's laws.

No deep-learning stack: the policy is linear in what the paper's shepherd knows
(``obs="paper"``: x_T, y, w_T, ẋ_T) plus a bias, u = W·[obs, 1], clipped to the action bound.
Each iteration samples a population of W from a Gaussian, runs every candidate on the same
training placements at once in one ShepherdingVectorEnv (all episodes stepped in Rust), and
refits the Gaussian to the best. The result is scored on held-out placements against the
sampled-data Lyapunov law and the farthest-agent baseline, acting through the same
environment (same period, bound, reward and episodes).

    python3 examples/python/train.py                 # ~1 minute on 2 cores
    python3 examples/python/train.py --iterations 2 --population 6 --plot ""   # smoke test
"""

import argparse
import time

import numpy as np

import shepherd.gym as sg
from shepherd.gym import policies

FEATURES = 9  # obs "paper" (4 × 2) and a bias
SCALE = np.array([0.1, 0.1, 0.1, 0.1, 1.0, 1.0, 1.0, 1.0])


def features(obs):
    # Positions are ~10, forces and velocities ~1: scale them alike so one step size of the
    # search suits every weight.
    o = np.asarray(obs, dtype=np.float64).reshape(len(obs), -1) * SCALE
    return np.hstack([o, np.ones((len(o), 1))])


def episode_returns(env, act):
    """Runs one episode in every environment of `env` (a vector env) and returns each one's
    return and whether it reached the goal; `act(obs)` gives the (n, 2) actions."""
    n = env.num_envs
    obs, _ = env.reset(seed=env_seed(env))
    total = np.zeros(n)
    done = np.zeros(n, dtype=bool)
    reached = np.zeros(n, dtype=bool)
    while not done.all():
        obs, r, term, trunc, info = env.step(act(obs))
        total += np.where(done, 0.0, r)
        reached |= ~done & (info["stop_reason"] == "target_reached")
        done |= term | trunc
    return total, reached


def env_seed(env):
    return env.seeds_from


def make_env(n_envs, seeds, args):
    env = sg.ShepherdingVectorEnv(n_envs, set={"run.t_max": args.t_max, "scenario.n_sheep": args.sheep},
                                  control_period=args.period, obs="paper")
    env.seeds_from = list(seeds)
    return env


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=25)
    ap.add_argument("--population", type=int, default=24)
    ap.add_argument("--elite", type=float, default=0.25, help="fraction kept each iteration")
    ap.add_argument("--train-seeds", type=int, default=4, help="training placements (seeds 100..)")
    ap.add_argument("--test-seeds", type=int, default=20, help="held-out placements (seeds 1..)")
    ap.add_argument("--sheep", type=int, default=10)
    ap.add_argument("--t-max", type=float, default=60.0)
    ap.add_argument("--period", type=float, default=0.05)
    ap.add_argument("--seed", type=int, default=0, help="the search's own random seed")
    ap.add_argument("--plot", default="docs/gym-train.png", help="learning-curve PNG ('' for none)")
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
        w_env = np.repeat(ws, k, axis=0)  # env j runs candidate j // k

        def act(obs):
            return np.einsum("eaf,ef->ea", w_env, features(obs)).astype(np.float32)

        total, reached = episode_returns(train, act)
        score = total.reshape(p, k).mean(axis=1)
        elite = ws[np.argsort(score)[-n_elite:]]
        mean, std = elite.mean(axis=0), elite.std(axis=0) + 0.05 / (1 + it)
        curve.append((score.mean(), score.max(), reached.reshape(p, k).mean()))
        print(f"iteration {it + 1:2d}: mean return {score.mean():8.2f}, best {score.max():8.2f}, "
              f"reached {100 * reached.mean():5.1f} %  ({time.time() - t0:.1f} s)", flush=True)
    train.close()

    test = make_env(args.test_seeds, range(1, args.test_seeds + 1), args)
    learnt = lambda obs: np.einsum("af,ef->ea", mean, features(obs)).astype(np.float32)  # noqa: E731
    rows = {"learnt (CEM, linear)": learnt, "lyapunov_sampled": policies.lyapunov(test),
            "farthest": policies.farthest(test)}
    scores = {}
    print(f"\nheld-out placements (seeds 1..{args.test_seeds}), N = {args.sheep}, t_max = {args.t_max}:")
    for name, act in rows.items():
        total, reached = episode_returns(test, act)
        scores[name] = (total.mean(), reached.mean())
        print(f"  {name:22s} mean return {total.mean():8.2f}   reached {100 * reached.mean():5.1f} %")
    test.close()

    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        c = np.array(curve)
        fig, ax = plt.subplots(figsize=(7, 4))
        it = np.arange(1, len(c) + 1)
        ax.plot(it, c[:, 0], label="population mean (training placements)")
        ax.plot(it, c[:, 1], label="best candidate (training placements)")
        for (name, (ret, _)), style in zip(scores.items(), ("-", "--", ":")):
            ax.axhline(ret, color="grey", linestyle=style, linewidth=1, label=f"{name}, held-out: {ret:.1f}")
        ax.set_xlabel("CEM iteration")
        ax.set_ylabel("episode return")
        ax.set_title(f"Linear policy on obs=\"paper\", N = {args.sheep}, T = {args.period}")
        ax.legend(fontsize=8, loc="lower right")
        fig.tight_layout()
        fig.savefig(args.plot, dpi=110)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
