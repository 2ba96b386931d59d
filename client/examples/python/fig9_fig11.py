# %% [markdown]
# # Fig. 9 and Fig. 11 of the perching paper, from Python
#
# The landing envelopes of the paper's Fig. 9 (vertical wall, 20 deg pitch, inverted) and
# the design comparison of Fig. 11 (2x normal foam damping against the baseline), run with
# `import perch` on the same C++ code as `perch run`, analysed with pandas and drawn with
# matplotlib. Cells marked `# %%` open as a notebook (Jupyter, VS Code).
#
# Run it as a script:
#
#     PYTHONPATH=build/python /usr/bin/python3 client/examples/python/fig9_fig11.py [OUT_DIR]
#
# `PERCH_EXAMPLE_SAMPLES` sets the Monte Carlo samples per cell (the shipped sweeps use 20;
# the test suite runs it with 2).

# %%
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")  # files only; drop this line in a notebook
import matplotlib.pyplot as plt

import perch

HERE = os.path.dirname(os.path.abspath(__file__))
EXAMPLES = os.path.dirname(HERE)
OUT = sys.argv[1] if len(sys.argv) > 1 else "out/python-example"
SAMPLES = int(os.environ.get("PERCH_EXAMPLE_SAMPLES", "20"))
THREADS = int(os.environ.get("PERCH_EXAMPLE_THREADS", os.cpu_count() or 1))
os.makedirs(OUT, exist_ok=True)
print(f"perch {perch.__version__} ({perch.git_commit}), {SAMPLES} samples per cell")

# %% [markdown]
# ## Fig. 9: the envelope of three configurations
# A sweep is a YAML file, YAML text or a dict with the same keys; here the shipped Fig. 9
# sweep with the number of samples changed.

# %%
fig9 = perch.run({"extends": os.path.join(EXAMPLES, "fig9-configurations.yaml"),
                  "samples_per_cell": SAMPLES}, threads=THREADS, progress=True)
print(fig9)
fig9.panels[["panel", "success_cells", "success_area_m2_s2", "min_perch_vn_m_s",
             "max_perch_vn_m_s"]]

# %%
fig = fig9.plot()
fig.savefig(os.path.join(OUT, "fig9.png"), dpi=120)

# %% [markdown]
# The cells are `envelope.csv` as a DataFrame. The largest perching speed per tangential
# velocity row of the vertical wall (cells that perch with p >= 0.5):

# %%
cells = fig9.cells
wall = cells[(cells.configuration == "vertical") & (cells.p_hat >= 0.5)]
max_vn = wall.groupby("tangential_velocity_m_s")["normal_velocity_m_s"].max()
print(max_vn.head())

# %% [markdown]
# ## Fig. 11: doubling the normal foam damping
# The baseline is the vertical wall; the design doubles `foam.normal_damping` (the shipped
# sweep re-centres its uncertainty). `compare` counts the cells that change sides of
# p = 0.5; the plot draws the design's envelope with the baseline's boundary dashed.

# %%
base = perch.run({"extends": os.path.join(EXAMPLES, "vertical-wall.yaml"),
                  "samples_per_cell": SAMPLES}, threads=THREADS, progress=True)
damped = perch.run({"extends": os.path.join(EXAMPLES, "fig11-2x-normal-damping.yaml"),
                    "samples_per_cell": SAMPLES}, threads=THREADS, progress=True)
cmp = base.compare(damped)
print(cmp)
print(cmp.text)

# %%
fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
cmp.plot(ax=axes[0])
axes[0].set_title("2x normal foam damping (dashed: baseline boundary)")
for env, label in [(base, "baseline"), (damped, "2x normal damping")]:
    c = env.cells
    row = c[c.tangential_velocity_m_s == c.tangential_velocity_m_s.min()]
    axes[1].plot(row.normal_velocity_m_s, row.p_hat, marker="o", markersize=3, label=label)
axes[1].axhline(0.5, color="grey", linestyle=":")
axes[1].set_xlabel("normal velocity v_n (m/s) at v_t = 0")
axes[1].set_ylabel("success probability")
axes[1].legend()
fig.tight_layout()
fig.savefig(os.path.join(OUT, "fig11.png"), dpi=120)

# %%
panel = cmp.panels.iloc[0]
summary = {
    "samples_per_cell": SAMPLES,
    "fig9_panels": fig9.panels["panel"].tolist(),
    "fig9_success_cells": fig9.panels["success_cells"].tolist(),
    "fig11_cells_gained": int(panel.cells_gained),
    "fig11_cells_lost": int(panel.cells_lost),
    "fig11_area": [float(panel.base_success_area), float(panel.new_success_area)],
    "fig11_max_perch_vn": [float(panel.base_max_perch_vn), float(panel.new_max_perch_vn)],
}
with open(os.path.join(OUT, "summary.json"), "w") as f:
    json.dump(summary, f, indent=1)
print(json.dumps(summary))
