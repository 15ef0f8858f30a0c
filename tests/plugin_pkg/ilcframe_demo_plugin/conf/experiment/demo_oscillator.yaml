# @package _global_
# A mass-spring-damper under P feedback learning a force feedforward by PD-type ILC (ilcframe_demo_plugin).
# Another law: learner.name=<law> without the keys it lacks, e.g. learner.name=p_type '~learner.kLD'.
experiment_name: demo_oscillator

campaign:
  n_trials: 8

plant:
  mass_kg: 0.5
  stiffness_N_per_m: 20.0
  damping_Ns_per_m: 1.0
  noise_N: 0.001
controller:
  kP_N_per_m: 40.0
learner:
  name: pd_type
  kLP: 15.0
  kLD: 30.0
  q_filter:
    cutoff_hz: 4.0
