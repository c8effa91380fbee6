# The one source of parameters (loaded and validated by src/drillpinn/config.py).
# Defaults are the paper's dataset (design.md decision 4).
simulate:
  seed: 2024
  n_wells: 1000
  length_min: 2500.0    # L ~ U[length_min, length_max] [m]
  length_max: 4000.0
  mu_s_min: 0.2         # mu_s ~ U[mu_s_min, mu_s_max]
  mu_s_max: 0.8
  ratio_min: 0.3        # mu_k = r * mu_s, r ~ U[ratio_min, ratio_max]
  ratio_max: 0.9
  omega_c: 1.5          # stick/slip threshold [rad/s]
  rpm: 60.0             # target, reached through the reference's 1-s set-point lag
  duration: 100.0       # [s]
  surface_rate_hz: 20   # surface signals decimated from the simulator's 100 Hz
  well: wellB           # or a survey CSV (md_m, inc_deg)
  variant: reference    # reference | corrected (README: simulator variants)
  n_cells: 1000
  label_dt: 0.2         # state labels every label_dt seconds ...
  label_depths: 100     # ... at label_depths depths from 0 to L
split:
  seed: 7
  val_fraction: 0.2
