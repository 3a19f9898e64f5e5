# %% [markdown]
# # fjtune from Python
# A notebook-style walk through the module (cells marked `# %%` run in Jupyter, VS Code or as a
# plain script: `python3 examples/python_quickstart.py`). Build first (`make`), then either
# `make install` or point Python at the build tree: `PYTHONPATH=build/python`.
# Plotting needs matplotlib (Debian: python3-matplotlib); without it the numbers still print.

# %%
import fjtune

print("fjtune", fjtune.__version__, fjtune.git_describe)

# %% [markdown]
# ## One run, and one parameter changed
# `set` takes the same keys as `fjtune simulate --set` (`fjtune config --keys` lists them all).

# %%
nominal = fjtune.simulate(controller="pi")
stiff = fjtune.simulate(controller="pi", set={"plant.K": 40})
for name, run in (("K default", nominal), ("K = 40", stiff)):
    print(f"{name:10} {run.status:8} itae_theta {run.metrics['itae_theta']:.4g} rad s^2, "
          f"max |e_q| {run.metrics['max_abs_e_q']:.4g} rad")

# %% [markdown]
# ## PI against sliding mode, tuned
# A short search (few evaluations) to keep the example quick; `fjtune tune` defaults are larger.

# %%
budget = {"tuning.starts": 2, "tuning.global_evaluations": 60, "tuning.local_evaluations": 40}
tuned = fjtune.tune(controller="smc", seed=1, set=budget)
print("SMC", tuned["status"], "cost", tuned["initial"]["cost"], "->", tuned["cost"])
smc = fjtune.simulate(controller="smc", set={f"controller.smc.{k}": v for k, v in tuned["gains"].items()})

# %% [markdown]
# ## The trajectories (NumPy arrays)

# %%
try:
    import matplotlib

    matplotlib.use("Agg")  # files, no display needed
    import matplotlib.pyplot as plt
except ImportError:
    plt = None
    print("matplotlib not installed: no figure (apt-get install python3-matplotlib)")

if plt:
    fig, (ax_q, ax_e) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    ax_q.plot(nominal.trajectory["t"], nominal.trajectory["q_ref"], "k--", label="reference")
    for label, run in (("PI", nominal), ("PI, K = 40", stiff), ("SMC, tuned", smc)):
        t = run.trajectory["t"]
        ax_q.plot(t, run.trajectory["q"], label=label)
        ax_e.plot(t, run.trajectory["q_ref"] - run.trajectory["q"], label=label)
    ax_q.set_ylabel("link position q [rad]")
    ax_e.set_ylabel("error q_ref - q [rad]")
    ax_e.set_xlabel("time t [s]")
    ax_q.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig("python_quickstart.svg")
    print("wrote python_quickstart.svg")

# %% [markdown]
# ## Robustness, briefly
# 50 Monte Carlo draws of the plant around its datasheet values (`[uncertainty]`).

# %%
rob = fjtune.robustness(samples=50, seed=2, set={"robustness.sweep_points": 3, "robustness.worst_evaluations": 30})
for c in rob["candidates"]:
    mc = rob["controllers"][c]["monte_carlo"]
    print(f"{c:4} P(spec met) {mc['spec_probability']:.2f}, cost median {mc['cost']['p50']:.4g}")
