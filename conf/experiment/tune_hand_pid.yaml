# @package _global_
# Tune the index finger's computed-torque PID gains (SPEC §2, Table 3) with a TPE study, on the fitness the GA of
# SPEC §2 uses: E (eq. 22) of the 20 s reach on a plant equal to the model:
#   python -m ilcframe -m experiment=tune_hand_pid hydra.sweep.dir=trials/tune_hand_pid/a
# Each study trial is a one-trial hand campaign: the PID alone (the learning gains are zero, and trial 1's
# feedforward is zero anyway), so its total_error_E is the GA's fitness for those gains. The search box is the
# GA's (ilcframe.hand.tuning.tune_pid): KP, KD in [1, 1000], KI in [0, 1000]. docs/sweeps.md compares TPE with the
# GA on this fitness (python -m ilcframe.bench hand --cases tpe_vs_ga).
defaults:
  - hand_ilc
  - _self_

campaign:
  n_trials: 1
  progress: false

hand:
  active: [index]
  plant:                        # the plant is the model: the GA's fitness (plant = model, SPEC §2)
    mass_scale: 1.0
    viscous_friction: 0.0

controller:
  name: pid
learner:
  gain_matrix: identity         # no inertia table to build: nothing is learnt
  kLP: 0.0
  kLD: 0.0

hydra:
  sweep:
    dir: trials/tune_hand_pid/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      controller.gains.index.kp.0: interval(1.0, 1000.0)
      controller.gains.index.kp.1: interval(1.0, 1000.0)
      controller.gains.index.kp.2: interval(1.0, 1000.0)
      controller.gains.index.ki.0: interval(0.0, 1000.0)
      controller.gains.index.ki.1: interval(0.0, 1000.0)
      controller.gains.index.ki.2: interval(0.0, 1000.0)
      controller.gains.index.kd.0: interval(1.0, 1000.0)
      controller.gains.index.kd.1: interval(1.0, 1000.0)
      controller.gains.index.kd.2: interval(1.0, 1000.0)
    study:
      study_name: tune_hand_pid
      storage: sqlite:///${hydra.sweep.dir}/study.db
      n_trials: 60              # the study's total, counted across resumes
      n_jobs: 1
      direction: minimize
      sampler:
        _target_: optuna.samplers.TPESampler
        seed: 0
        n_startup_trials: 10    # random draws before TPE models the objective (9 parameters)
      objective:
        metric: null            # the experiment's primary metric: total_error_E, rad^2 s
        reduce: last            # the one trial
        diverged: 100.0         # unstable gains diverge (their E is infinite): told a value far above a stable
                                # run's (about 0.02 to 2 here), so TPE learns to avoid them; the study still
                                # exits 4 and lists them, as any sweep with a diverged job does
