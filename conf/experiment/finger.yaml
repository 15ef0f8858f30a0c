# @package _global_
# One velocity-controlled finger (SPEC §1 rig, 0.15 m link, 7 N m limit) tracking a quintic joint trajectory
# under PD feedback plus PD-type ILC feedforward (SPEC eqs. 6-7), against gravity, joint friction and an unknown
# tip payload. Keys are documented in ilcframe/finger/campaign.py and ilcframe/finger/rig.py.
experiment_name: finger

campaign:
  n_trials: 15

plant:                         # the "real" rig; the PD controller knows none of these
  link_length: 0.15            # m
  link_width: 0.020            # m
  link_mass: 0.08              # kg
  joint_inertia: 5.0e-3        # kg m^2, rotor + link about the joint
  payload_mass: 0.10           # kg at the tip, unknown to the controller
  tilt_deg: 15.0               # plate tilt from vertical (gravity in the plane: g cos(tilt))
  viscous_friction: 0.05       # N m s/rad
  coulomb_friction: 0.02       # N m
  torque_constant_factor: 1.0
  tau_limit: 7.0               # N m
  torque_noise_std: 0.002      # N m
  physics_dt: 0.001            # s
  control_dt: 0.005            # s

task:
  theta_start_deg: 20.0
  theta_end_deg: 110.0
  hold_before: 0.2             # s
  move_time: 1.2               # s, quintic rest-to-rest
  hold_after: 0.6              # s

controller:                    # eq. 6 feedback
  kP: 2.0                      # N m/rad
  kD: 0.1                      # N m s/rad

model:                         # what a model-based learner believes (no payload, gravity or Coulomb friction)
  joint_inertia: 5.0e-3        # kg m^2
  viscous_friction: 0.05       # N m s/rad

learner:                       # eq. 7
  name: pd_type                # pd_type | p_type | norm_optimal (then set q_filter.cutoff_hz: null)
  kLP: 1.0
  kLD: 1.5
  q_filter:
    cutoff_hz: 5.0             # zero-phase Butterworth; null = no Q-filter; must be < Nyquist (100 Hz)
    order: 2
  norm_optimal:                # only for name: norm_optimal, on the lifted model of the PD loop
    qe: 1.0                    # weight on the predicted error, 1/rad^2
    s: 1.0e-4                  # weight on the feedforward change, 1/(N m)^2
