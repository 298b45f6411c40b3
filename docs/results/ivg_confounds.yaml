title: "Lift-R from state: what holds IVG(5) back (confound tests, thesis 4.6)"
table: tabletop
intro: |
  [ivg.md](ivg.md)'s IVG(5) on Lift-R from state plateaued: its training episodes
  returned about 80 on average from 150K to 345K environment steps, and its greedy
  policy lifted in none of 10 episodes. Here the same command (the control) runs beside
  one change at a time, with the same seed, on the 2-core CPU machine, two runs at a
  time with one core each, each stopped by hand at a checkpoint after about an hour
  (58-67 min) so that the next change could take its core (`--resume` continues each
  exactly). Greedy and sampled returns are of each run's last policy on the same 10
  seeded episodes (`evaluate_policy.py`; sampled with `--sample`, the Gaussian drawn as
  in the training episodes); the "best evaluated policy" is the one whose greedy
  evaluation during training (10 other seeded episodes every 25,000 steps,
  `--eval-every`) was best. An episode lifts when its final LIFT reward exceeds 1.5 (the
  cube held above 3 cm). The bar (issue): greedy return within 20% of the scripted
  controller's 351 (at least 281), 8 of 10 episodes lifting.
notes: |
  None of the three changes brings IVG(5) closer to the bar; the control stays ahead
  (figure: the training returns against environment steps and wall time, the greedy
  evaluations during training as circles). Mean training return over successive 50K
  environment steps, and the episodes returning more than 300 (a lift held):

  | run | 0-50K | 50-100K | 100-150K | 150-200K | 200-250K | 250-300K | episodes > 300 |
  |---|---|---|---|---|---|---|---|
  | control | 15.6 | 53.4 | 85.0 | 66.0 | 90.8 (to 218K) | – | 24 of 1,089 |
  | one update per step | 23.2 | 38.6 (to 83K) | – | – | – | – | 0 of 415 |
  | learning rate 1e-4 | 7.1 | 11.4 | 14.6 | 16.4 | 24.9 | 20.9 (to 288K) | 0 of 1,442 |
  | λ 1e-3 | 6.8 | 29.1 | 47.9 | 63.0 | 50.1 | 37.4 (to 281K) | 0 of 1,405 |

  - **Four times the updates per step** learns no faster per environment step (38.7
    against the control's 37.1 over the same 50-83K steps) and gets 2.4 times fewer
    steps into the same wall time.
  - **A third of the learning rate** learns much more slowly: at 200-288K steps its
    training returns (21-25) are where the control's were at 25-50K (24.8).
  - **A tenth of the KL weight** (λ 1e-3) learns more slowly than the control and then
    falls back (63.0, then 50.1 and 37.4); none of its episodes lifts. Its policy's
    standard deviation did not fall with λ: along two greedy episodes its median per
    action was 0.52-0.79 at 150K steps, against the control's 0.38-0.99 at 218K (both
    far above what a grasp's precision needs; the training episodes draw from it).
  - **Greedy against sampled**: the control's greedy policy lifts at times where its
    sampled one never does: its last policy 0/10 greedy and 0/10 sampled (120 ± 45
    against 106 ± 23), but copies of its checkpoint taken every 20 minutes and
    evaluated the same way gave, greedy / sampled, 115 (2/10 lifted) / 85 (0/10) at
    63,600 steps, 86 (0/10) / 87 (0/10) at 131,000 and 172 (3/10) / 74 (0/10) at
    197,400. The greedy policy swings from checkpoint to checkpoint; the training
    returns understate it. Keeping the best evaluated policy (`--eval-every`) did not
    reach the bar either: 52 ± 75 and 71 ± 57, none lifting, for the learning-rate and
    λ rows.

  What remains is the exploration noise (a policy standard deviation of about 0.4-1 in
  action units after 150-220K steps, which neither λ 0.01 nor 1e-3 brings down) and the
  budget: the thesis's Lift-R curves run for millions of steps with many actors. Not
  run here: a lower floor or a learned target for the policy's standard deviation, the
  control continued past 218K steps with `--eval-every`, and more seeds.

  The 20-minute copies were made by copying `checkpoints/last.pt` to
  `snapshots/at_<minutes>min.pt` while the run went on, and evaluated with
  `python scripts/evaluate_policy.py --checkpoint runs/lift_confounds/ivg5_ratio025/snapshots/at_<minutes>min.pt --episodes 10 [--sample] --no-video --out ...`.
  The standard deviations are the policy's along the greedy episodes of seeds 20001 and
  20002 (`metrics.csv`'s `policy_std` logs it for runs from now on).
rows:
  - name: IVG(5), control
    change: "ivg.md's IVG(5) command: one learner update per four environment steps (`--update-ratio 0.25`), learning rate 3e-4 and λ 0.01 (the cpu configuration); stopped by hand at its checkpoint after 67 minutes, to free its core for the λ row (`--resume` continues it exactly)"
    commands:
      - python scripts/train_ivg.py --task Lift-R --observations state --agent ivg --actors 0 --update-ratio 0.25 --hours 2.0 --env-steps 1000000 --eval-episodes 10 --out runs/lift_confounds/ivg5_ratio025
      - python scripts/evaluate_policy.py --checkpoint runs/lift_confounds/ivg5_ratio025/checkpoints/last.pt --episodes 10 --no-video --out runs/lift_confounds/ivg5_ratio025/eval
      - python scripts/evaluate_policy.py --checkpoint runs/lift_confounds/ivg5_ratio025/checkpoints/last.pt --episodes 10 --sample --no-video --out runs/lift_confounds/ivg5_ratio025/eval_sampled
    run: runs/lift_confounds/ivg5_ratio025
  - name: IVG(5), one update per step
    change: "one learner update per environment step (`--update-ratio 1.0`), four times the control's; one change; stopped by hand at its checkpoint after 62 minutes, to free its core for the learning-rate row"
    commands:
      - python scripts/train_ivg.py --task Lift-R --observations state --agent ivg --actors 0 --update-ratio 1.0 --hours 2.0 --env-steps 1000000 --eval-episodes 10 --out runs/lift_confounds/ivg5_ratio1
      - python scripts/evaluate_policy.py --checkpoint runs/lift_confounds/ivg5_ratio1/checkpoints/last.pt --episodes 10 --no-video --out runs/lift_confounds/ivg5_ratio1/eval
      - python scripts/evaluate_policy.py --checkpoint runs/lift_confounds/ivg5_ratio1/checkpoints/last.pt --episodes 10 --sample --no-video --out runs/lift_confounds/ivg5_ratio1/eval_sampled
    run: runs/lift_confounds/ivg5_ratio1
  - name: IVG(5), learning rate 1e-4
    change: "Adam's learning rate 1e-4 (`--learning-rate 1e-4`; the control's 3e-4, the thesis's IVG 5e-5, its MPO and SVG(0) 1e-4); one change; greedy evaluations every 25,000 steps (`--eval-every`, which leaves the training as it is); stopped by hand at its checkpoint after 60 minutes"
    commands:
      - python scripts/train_ivg.py --task Lift-R --observations state --agent ivg --actors 0 --update-ratio 0.25 --learning-rate 1e-4 --hours 1.3 --env-steps 1000000 --eval-episodes 10 --eval-every 25000 --out runs/lift_confounds/ivg5_lr1e4
      - python scripts/evaluate_policy.py --checkpoint runs/lift_confounds/ivg5_lr1e4/checkpoints/last.pt --episodes 10 --no-video --out runs/lift_confounds/ivg5_lr1e4/eval
      - python scripts/evaluate_policy.py --checkpoint runs/lift_confounds/ivg5_lr1e4/checkpoints/best.pt --episodes 10 --no-video --out runs/lift_confounds/ivg5_lr1e4/eval_best
      - python scripts/evaluate_policy.py --checkpoint runs/lift_confounds/ivg5_lr1e4/checkpoints/last.pt --episodes 10 --sample --no-video --out runs/lift_confounds/ivg5_lr1e4/eval_sampled
    run: runs/lift_confounds/ivg5_lr1e4
  - name: IVG(5), λ 1e-3
    change: "the KL weight λ of eq. 4.22 at 1e-3 (`--kl-weight 1e-3`; the control's and the thesis's IVG 0.01, the thesis's SVG(0) 1e-3); one change; greedy evaluations every 25,000 steps; stopped by hand at its checkpoint after 58 minutes"
    commands:
      - python scripts/train_ivg.py --task Lift-R --observations state --agent ivg --actors 0 --update-ratio 0.25 --kl-weight 1e-3 --hours 1.2 --env-steps 1000000 --eval-episodes 10 --eval-every 25000 --out runs/lift_confounds/ivg5_kl1e3
      - python scripts/evaluate_policy.py --checkpoint runs/lift_confounds/ivg5_kl1e3/checkpoints/last.pt --episodes 10 --no-video --out runs/lift_confounds/ivg5_kl1e3/eval
      - python scripts/evaluate_policy.py --checkpoint runs/lift_confounds/ivg5_kl1e3/checkpoints/best.pt --episodes 10 --no-video --out runs/lift_confounds/ivg5_kl1e3/eval_best
      - python scripts/evaluate_policy.py --checkpoint runs/lift_confounds/ivg5_kl1e3/checkpoints/last.pt --episodes 10 --sample --no-video --out runs/lift_confounds/ivg5_kl1e3/eval_sampled
    run: runs/lift_confounds/ivg5_kl1e3
