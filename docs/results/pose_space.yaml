title: "Algorithm 2 in pose space: what each confound changes"
intro: |
  Controlled ablations of the SE3-Pose-Net that servoes in its own pose space (thesis
  Algorithm 2, no data association). Every row is the `cpu_servo` recipe (60×80 clouds,
  width 12, 4500 iterations of batch 16, masks also fitted to the link labels, deltas in
  each pose's frame) on the same 20,010-frame data set and seed, with the one change its
  second column names. Each is measured on the 11 benchmark tasks of seed 0 (25° off on
  six joints, 200 steps, u_max = 1 rad/s along the direction, the speed decaying once the
  residual is below a quarter of its initial value) by Gauss-Newton and backprop in pose
  space, and by `--sensitivity`: how far 0.1 rad of each joint moves the encoded poses
  (‖Δp‖ over the K 3×4 poses, median over the 11 goals) and the cosine between the
  transition's predicted change and the encoded one. The true link poses move by 0.394
  0.364 0.323 0.289 0.245 0.200 per 0.1 rad of s0 … w1 (w0/s0 0.62, w1/s0 0.51), so a
  pose space that follows the links has w0/s0 and w1/s0 well above the 0.25 aimed at.
  Success: all six joints within 2.5°.
notes: |
  ## What the tables show

  Gauss-Newton in the network's own pose space (Algorithm 2) servoes the benchmark once
  two things hold, each measured as one change: each pose's translation is its mask's
  mean point (the rows "poses on their masks' mean points", the authors' `pose_center`
  option), and the controller commands the Gauss-Newton step's own length, at most
  u_max (`--speed step`), instead of u_max along the direction with the speed decaying
  with the residual. The shipped model (`se3posenet_posespace_cpu.pt`, the exact-centre
  recipe at 120×160) then servoes **9/11, 9/11 and 8/11** tasks of seeds 0-2 (mean final
  errors 0.43-0.53°, none diverged), against 5/11, 1/11 and 5/11 with the decaying speed.
  Neither change alone servoes: the baseline and +JA with the step rule 0/11.
  - Joint angles into the shipped recipe (+JA at 120×160, one change; the thesis's answer
    to the wrist, "SE3-Pose-Nets do overcome this problem given input joint angles"):
    a lower flow error (0.270 against 0.332 cm²) but the same wrist share (w0/s0 0.07,
    w1/s0 0.10), Gauss-Newton 3/11 (w0 left 1.5-6.5° off on the eight failures) and
    backprop 0/11. Here the joint angles sharpen the flow, not the poses' turn.
  - The pose head on the whole bottleneck map (the authors' encoder: `--pose-grid 4 5`,
    every cell of the 4×5 map its own weights, where the shipped recipe pools it to 3×4;
    one change at 120×160): a lower flow error (0.304 against 0.332 cm²) and the same
    wrist share (w0/s0 0.07, w1/s0 0.10; the deltas hold 5% and 6% of a w0 and a w1
    turn), but Gauss-Newton 1/11, 0/11 and 0/11 on seeds 0-2 (against 9/11, 9/11, 8/11),
    and backprop 0/11. The failures are w0's (24-39° off on average over a seed's tasks,
    up to 170° where a task diverged); why it servoes worse than the pooled head was not
    isolated. On the whole map the wrist's turn is no better seen.
  - Each link's turn about its centroid put into the loss directly (rows "centred link
    flow loss", 60×80, against the exact mask-mean row): at weight 0.1 training turns
    unstable (validation 1.13 cm² at best, 10.1 at the end) and nothing servoes; at 0.02
    w1/s0 rises from 0.09 to 0.13 and w0/s0 from 0.07 to 0.08, far from 0.25, with a
    worse flow (0.68 cm² at best against 0.31) and Gauss-Newton 1/11 (0/11 with the step
    rule; the exact mask-mean row 2/11). Fitting the small
    links' turns costs the flow more than it buys the wrist.
  - Why the decaying speed left the wrist out (`metrics.csv` of the 120×160 run): w0 was
    still converging when the 200 steps ended (task 1: −10.7° at step 100, −4.4° at
    200; task 3: 41.9° → 20.1°). The decay scales the command with the residual once it
    is below a quarter of its initial value; the residual is mostly the shoulders' (their
    parts are large and move most), so once they arrive the command is a few hundredths
    of u_max while the wrist is still degrees off. The Gauss-Newton step's own length is
    each joint's remaining angle over the prediction horizon, the wrist's included.
  - u_max along the direction throughout (the authors' code's rule, decaying by 0.999 a
    step only once the pose loss is small): 0/11, the arm chattering (s0 up to 17° off):
    near the goal the direction is mostly the encoder's noise.
  - The recipe's other parts, measured with the step rule on seed 0: at 60×80 the exact
    centres servo 2/11, 5/11, 4/11 on seeds 0-2 and the centres with predicted offsets
    8/11, 5/11, 5/11 (resolution is the lever that moved the exact centres from 11 to 26
    of 33 tasks); twice the training (9000 iterations): 0/11; wrist-biased data: 7/11.
  - Table 3.2's perturbations in pose space (the shipped model, step rule, seed 0):
    depth noise 10/11, camera 10 cm forward 7/11, turned 10° left 4/11 and right 1/11, a
    distractor 3/11, an occluding block 0/11. The model was trained on the plain scene;
    the centroid-space model, trained with clutter and moved cameras, keeps 11/11 beside
    a distractor ([visuomotor.md](visuomotor.md)). The same pose-space recipe trained on
    that clutter and moved-camera set (row "clutter data") does not servo at all: 0/11,
    every task diverging (its validation flow error 2.66 cm² at best, 4.98 at the end).
  - **Backprop** fails in pose space whatever its speed (0/11 with the decay starting at
    0.25, 0.05 or 0.01 of the initial residual; the wrist ends 21° and 19° off of 25°),
    and it fails on the encoder's poses themselves: servoed kinematically on the
    encoder's own rendered Jacobian (`--encoder-bound`, a perfect transition), backprop
    reaches 0/11 (w0 20.8°, w1 13.8° left). Its gradient Jᵀr weighs each joint by the
    square of how far it moves the poses, and the learned poses move for w0 and w1 by
    0.07 and 0.10 of s0 (weights 0.005 and 0.01), where the true link poses move by 0.62
    and 0.51 of s0; on those true poses the same backprop servoes 11/11 (row "oracle,
    backprop"). Gauss-Newton's (JᵀJ + λI)⁻¹ gives every joint its share.
  - The wrist's share of the pose space is what remains short of the quarter of s0 aimed
    at (w0/s0 0.07, w1/s0 0.10 on the shipped model), and resolution does not move it:
    w0/s0 0.07, 0.07 and 0.06, w1/s0 0.09, 0.10 and 0.10 at 60×80, 120×160 and 240×320
    (the 120×160 model folded to take the thesis's 240×320 and fine-tuned there on 3000
    pairs, row "240×320": it servoes 5/11, 5/11 and 6/11 with the step rule, fewer than at
    120×160). The deltas hold a median 7% and 6% of a w0 and a w1 turn at 120×160, 8% and
    12% at 240×320 (`evaluate_flow.py --pose-geometry`; a shoulder turn: 39-57%): the
    wrist's motion is fitted as a translation of its centroid, its rotation barely
    learned. The
    camera sees little of it: over the data's single-joint pairs a radian of w0 or w1
    moves the visible points (Σ‖flow‖) by 0.047 and 0.042 of what a radian of s0 does, at
    both resolutions; a rotation of the hand about its own centroid moves its points by
    about 3 mm a pair, below the models' flow error (0.24-0.33 cm² per point).
  - Twice the motion per pair does not bring it in (row "pairs 0.133 s apart", 60×80,
    one change against the exact mask-mean row: pairs four frames apart on the same
    frames): w0/s0 0.06 and w1/s0 0.09 (against 0.07 and 0.09), the deltas hold 3% of a
    w0 turn and 3% of a w1 turn (against 8% and 6%), Gauss-Newton 1/11 and 0/11 with the
    step rule (against 3/11 and 2/11), backprop 0/11. A longer horizon doubles the
    hand's turn, but also the translation it rides on, and the normalised 3D loss weighs
    each point's error by its whole flow: the turn's share of the loss stays where it
    was.
  - The thesis's width does not bring it in either (row "width 32", 60×80, one change
    against the exact mask-mean row: every conv 32/12 as wide): w0/s0 0.06 and w1/s0
    0.08 (against 0.07 and 0.09), the deltas hold 8% and 9% of a w0 and a w1 turn
    (against 8% and 6%), a slightly lower flow error (0.284 against 0.309 cm²),
    Gauss-Newton 2/11 and 4/11 with the step rule (against 3/11 and 2/11), backprop
    0/11. Nor does five times the data (row "five times the data": 100,020 frames, the
    same 4,500 iterations): w0/s0 0.06 and w1/s0 0.10, the deltas hold 7% and 4% of a
    w0 and a w1 turn, Gauss-Newton 1/11 and 3/11 with the step rule, backprop 0/11.
    Nor do the two together (row "width 32 and five times the data"): the lowest flow
    error of the 60×80 rows (0.272 cm²), but w0/s0 0.05 and w1/s0 0.09, the deltas
    hold 3% and 4% of a w0 and a w1 turn, Gauss-Newton 2/11 and 2/11 with the step
    rule, backprop 0/11. With resolution (60×80 to 240×320) and training length (4,500
    to 18,000 iterations), which did not move the share either, each part of the
    thesis's scale has been tried alone, and two of them together, and none lifts the
    wrist's share above a tenth of s0's: what keeps the wrist's turn out is the
    objective, not the budget. The thesis's scale all
    at once (width 32 at 240×320 on 800K frames for 50K iterations) is not tried here.
  - Why the baseline's wrist was left out (the columns "share of a joint's turn in the
    deltas" and "pose centre to its link's points"): its learned poses of the lower
    forearm and hand sat 1.6 and 1.3 m from their points, and its deltas held 57% of a
    shoulder turn but 7% of a w0 turn and 3% of a w1 turn; the poses, tied to the deltas
    by the consistency loss, did not turn with the wrist. None of the rows without
    mask-mean centres moved it: joint angles into the encoder (+JA), the per-pair or
    link-relative flow losses, the authors' kernels, in-view data and tasks, the
    consistency weight (weakened, the wrist's share rises to 0.15 and the transition
    stops agreeing with the encoder), the consistency's gradient into the deltas, or
    18,000 iterations of the baseline.

  The validation flow MSE is on 512 pairs of the data set's own validation split (the
  best checkpoint's, which the servo runs use). The controller and the benchmark are
  sound: with the true link poses and the arm's kinematics in place of the network
  (the rows "oracle", last table) Gauss-Newton and backprop, both with the decaying
  speed, servo 11/11 to 0.00°: in the true pose space backprop's Jᵀr converges within the
  200 steps, so its failure on the learned poses is theirs, not the controller's.

  ## The camera and the wrist (measured 2026-12-24, 2-core CPU machine)

  `python scripts/arm_in_view.py --joint-range R --configurations 150 [--tasks 11 --seed S]
  [--camera X Y Z --aim X Y Z]` counts random configurations of the data's joint box whose
  lower forearm and hand touch no image border and whose hand covers at least 0.25% of
  the 320×240 image:

  | camera, joint box | in view | on the border | hand too small or hidden | hand pixels (median) |
  |---|---|---|---|---|
  | the scenario's, ±0.8 rad | 45% | 41% | 14% | 1013 |
  | the scenario's, ±0.6 rad | 51% | 41% | 8% | 1304 |
  | the scenario's, ±0.4 rad | 68% | 32% | 0% | 1681 |
  | at (1.753, 0.956, 1.565) m looking at (0.45, −0.65, 1.2), ±0.8 rad | 91% | 1% | 8% | 485 |

  The last was the best of 138 placements tried on 100 configurations each (distances
  1.4-2.1 m from six aim points, azimuths 0-40° from the scenario's, elevations 10-60°;
  92% there): no placement reaches 95%, because at any distance
  where the arm stays off the border the hand is hidden behind the arm, or too small, in
  7-14% of the configurations, and narrowing the box keeps too little of it for the
  benchmark's 25° offsets. The benchmark's starts are in view in 4, 3 and 3 of 11 tasks
  (seeds 0, 1, 2), its goals in 10, 9 and 10. The rows "baseline, in-view tasks" and
  "wrist in view" isolate what that costs.
rows:
  - name: baseline
    change: "none (the cpu_servo recipe)"
    commands:
      - python scripts/generate_data.py --scenario baxter --frames 20000 --joint-range 0.8 --sequence-frames 30 --seed 0 --workers 2 --out data/baxter_r08_s30
      - python scripts/train.py --model se3posenet --data data/baxter_r08_s30 --config cpu_servo --out runs/ablation/r0_baseline
      - python scripts/servo.py --checkpoint runs/ablation/r0_baseline/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r0_baseline/servo_poses
      - python scripts/evaluate_flow.py --checkpoint runs/ablation/r0_baseline/checkpoints/best.pt --data data/baxter_r08_s30 --split val --pairs 64 --pose-geometry --json runs/ablation/r0_baseline/geometry.json
    train_run: runs/ablation/r0_baseline
    servo_run: runs/ablation/r0_baseline/servo_poses
    geometry: runs/ablation/r0_baseline/geometry.json
  - name: consistency as the authors'
    change: "pose-consistency weight 10/24 (the authors' 10 on their ½·mean over the 12 entries; ours sums them)"
    commands:
      - python scripts/train.py --model se3posenet --data data/baxter_r08_s30 --config cpu_servo --consistency-weight 0.4167 --out runs/ablation/r2_consistency_authors
      - python scripts/servo.py --checkpoint runs/ablation/r2_consistency_authors/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r2_consistency_authors/servo_poses
    train_run: runs/ablation/r2_consistency_authors
    servo_run: runs/ablation/r2_consistency_authors/servo_poses
  - name: +JA
    change: "the encoder also gets the joint angles (se3posenet_ja)"
    commands:
      - python scripts/train.py --model se3posenet_ja --data data/baxter_r08_s30 --config cpu_servo --out runs/ablation/r1_ja
      - python scripts/servo.py --checkpoint runs/ablation/r1_ja/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r1_ja/servo_poses
    train_run: runs/ablation/r1_ja
    servo_run: runs/ablation/r1_ja/servo_poses
  - name: per-pair flow loss
    change: "each pair's flow loss over its own moving points, then the batch mean (the authors'), not the batch's moving points"
    commands:
      - python scripts/train.py --model se3posenet --data data/baxter_r08_s30 --config cpu_servo --flow-balance pairs --out runs/ablation/r3_pairs
      - python scripts/servo.py --checkpoint runs/ablation/r3_pairs/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r3_pairs/servo_poses
    train_run: runs/ablation/r3_pairs
    servo_run: runs/ablation/r3_pairs/servo_poses
  - name: authors' kernels
    change: "encoder kernels 9 7 5 3 3 (the authors'), not 3 everywhere"
    commands:
      - python scripts/train.py --model se3posenet --data data/baxter_r08_s30 --config cpu_servo --kernel-sizes 9 7 5 3 3 --out runs/ablation/r4_kernels
      - python scripts/servo.py --checkpoint runs/ablation/r4_kernels/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r4_kernels/servo_poses
    train_run: runs/ablation/r4_kernels
    servo_run: runs/ablation/r4_kernels/servo_poses
  - name: wrist-biased data
    change: "single-joint segments move w0 and w1 three times as often as each other joint (same frames, same seed)"
    commands:
      - python scripts/generate_data.py --scenario baxter --frames 20000 --joint-range 0.8 --sequence-frames 30 --seed 0 --workers 2 --joint-weights 1 1 1 1 3 3 1 --out data/baxter_r08_s30_w0w1x3
      - python scripts/train.py --model se3posenet --data data/baxter_r08_s30_w0w1x3 --config cpu_servo --out runs/ablation/r5_wrist_data
      - python scripts/servo.py --checkpoint runs/ablation/r5_wrist_data/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r5_wrist_data/servo_poses
    train_run: runs/ablation/r5_wrist_data
    servo_run: runs/ablation/r5_wrist_data/servo_poses
  - name: baseline, in-view tasks
    change: "none; the 11 tasks drawn so that start and goal show the lower forearm and hand whole (--in-view-tasks)"
    commands:
      - python scripts/servo.py --checkpoint runs/ablation/r0_baseline/checkpoints/best.pt --tasks 11 --seed 0 --in-view-tasks --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r0_baseline/servo_poses_inview
    train_run: runs/ablation/r0_baseline
    servo_run: runs/ablation/r0_baseline/servo_poses_inview
  - name: wrist in view, in-view tasks
    change: "data whose sequences start and aim where the wrist is whole in the image (--in-view), on the in-view tasks"
    commands:
      - python scripts/generate_data.py --scenario baxter --frames 20000 --joint-range 0.8 --sequence-frames 30 --seed 0 --workers 2 --in-view --out data/baxter_r08_s30_inview
      - python scripts/train.py --model se3posenet --data data/baxter_r08_s30_inview --config cpu_servo --out runs/ablation/r6_inview
      - python scripts/servo.py --checkpoint runs/ablation/r6_inview/checkpoints/best.pt --tasks 11 --seed 0 --in-view-tasks --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r6_inview/servo_poses_inview
    train_run: runs/ablation/r6_inview
    servo_run: runs/ablation/r6_inview/servo_poses_inview
  - name: weaker consistency
    change: "pose-consistency weight 10/240 (the authors' 1)"
    commands:
      - python scripts/train.py --model se3posenet --data data/baxter_r08_s30 --config cpu_servo --consistency-weight 0.0417 --out runs/ablation/r10_consistency_weak
      - python scripts/servo.py --checkpoint runs/ablation/r10_consistency_weak/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r10_consistency_weak/servo_poses
    train_run: runs/ablation/r10_consistency_weak
    servo_run: runs/ablation/r10_consistency_weak/servo_poses
  - name: link-relative flow loss
    change: "adds 0.1 × each moving link's flow error relative to its own motion, every link of every pair alike (ours)"
    commands:
      - python scripts/train.py --model se3posenet --data data/baxter_r08_s30 --config cpu_servo --link-flow-weight 0.1 --out runs/ablation/r9_link
      - python scripts/servo.py --checkpoint runs/ablation/r9_link/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r9_link/servo_poses
    train_run: runs/ablation/r9_link
    servo_run: runs/ablation/r9_link/servo_poses
  - name: +JA, link-relative flow loss
    change: "+JA and the link-relative flow loss (two changes: the +JA row is its reference)"
    commands:
      - python scripts/train.py --model se3posenet_ja --data data/baxter_r08_s30 --config cpu_servo --link-flow-weight 0.1 --out runs/ablation/r8_ja_link
      - python scripts/servo.py --checkpoint runs/ablation/r8_ja_link/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r8_ja_link/servo_poses
    train_run: runs/ablation/r8_ja_link
    servo_run: runs/ablation/r8_ja_link/servo_poses
  - name: +JA, kinematic chain
    change: "+JA and each link's pose predicted relative to the one before (--kinematic-chain, the authors' use_kinchain; the +JA row is its reference)"
    commands:
      - python scripts/train.py --model se3posenet_ja --data data/baxter_r08_s30 --config cpu_servo --kinematic-chain --out runs/ablation/r11_ja_chain
      - python scripts/servo.py --checkpoint runs/ablation/r11_ja_chain/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r11_ja_chain/servo_poses
    train_run: runs/ablation/r11_ja_chain
    servo_run: runs/ablation/r11_ja_chain/servo_poses
  - name: baseline, 9000 iterations
    change: "the baseline's run resumed to 9000 iterations (the sharpening schedule kept at 4500 iterations a stretch)"
    commands:
      - cp -r runs/ablation/r0_baseline runs/ablation/r0_long
      - python scripts/train.py --model se3posenet --data data/baxter_r08_s30 --config cpu_servo --iterations 9000 --schedule-iterations 4500 --resume --out runs/ablation/r0_long
      - cp -r runs/ablation/r0_long runs/ablation/r0_long.it9000
      - python scripts/servo.py --checkpoint runs/ablation/r0_long/checkpoints/last.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r0_long.it9000/servo_poses
    train_run: runs/ablation/r0_long.it9000
    servo_run: runs/ablation/r0_long.it9000/servo_poses
  - name: baseline, 13500 iterations
    change: "the baseline's run resumed to 13500 iterations (the sharpening schedule kept at 4500 iterations a stretch)"
    commands:
      - python scripts/train.py --model se3posenet --data data/baxter_r08_s30 --config cpu_servo --iterations 13500 --schedule-iterations 4500 --resume --out runs/ablation/r0_long
      - cp -r runs/ablation/r0_long runs/ablation/r0_long.it13500
      - python scripts/servo.py --checkpoint runs/ablation/r0_long/checkpoints/last.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r0_long.it13500/servo_poses
    train_run: runs/ablation/r0_long.it13500
    servo_run: runs/ablation/r0_long.it13500/servo_poses
  - name: baseline, 18000 iterations
    change: "the baseline's run resumed to 18000 iterations (the sharpening schedule kept at 4500 iterations a stretch)"
    commands:
      - python scripts/train.py --model se3posenet --data data/baxter_r08_s30 --config cpu_servo --iterations 18000 --schedule-iterations 4500 --resume --out runs/ablation/r0_long
      - cp -r runs/ablation/r0_long runs/ablation/r0_long.it18000
      - python scripts/servo.py --checkpoint runs/ablation/r0_long/checkpoints/last.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r0_long.it18000/servo_poses
    train_run: runs/ablation/r0_long.it18000
    servo_run: runs/ablation/r0_long.it18000/servo_poses
  - name: consistency into the deltas
    change: "the pose-consistency gradient also trains the transition's deltas (the authors' code's default; the thesis stops it)"
    commands:
      - python scripts/train.py --model se3posenet --data data/baxter_r08_s30 --config cpu_servo --consistency-into-deltas --out runs/ablation/r13_consistency_into_deltas
      - python scripts/servo.py --checkpoint runs/ablation/r13_consistency_into_deltas/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r13_consistency_into_deltas/servo_poses
    train_run: runs/ablation/r13_consistency_into_deltas
    servo_run: runs/ablation/r13_consistency_into_deltas/servo_poses
  - name: weaker consistency, into the deltas
    change: "the weaker consistency (the authors' 1) and its gradient into the deltas (two changes; the two rows above are its references)"
    commands:
      - python scripts/train.py --model se3posenet --data data/baxter_r08_s30 --config cpu_servo --consistency-into-deltas --consistency-weight 0.0417 --out runs/ablation/r14_weak_into_deltas
      - python scripts/servo.py --checkpoint runs/ablation/r14_weak_into_deltas/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r14_weak_into_deltas/servo_poses
    train_run: runs/ablation/r14_weak_into_deltas
    servo_run: runs/ablation/r14_weak_into_deltas/servo_poses
  - name: link-relative flow, relative consistency
    change: "the link-relative flow loss and each part's consistency error divided by its own predicted motion, weight 0.1 (ours; the link-relative row is its reference)"
    commands:
      - python scripts/train.py --model se3posenet --data data/baxter_r08_s30 --config cpu_servo --link-flow-weight 0.1 --relative-consistency --consistency-weight 0.1 --out runs/ablation/r15_link_relcons
      - python scripts/servo.py --checkpoint runs/ablation/r15_link_relcons/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r15_link_relcons/servo_poses
    train_run: runs/ablation/r15_link_relcons
    servo_run: runs/ablation/r15_link_relcons/servo_poses
  - name: poses on their masks' mean points
    change: "each pose's translation is its mask's mean point of the cloud plus the predicted offset (--mask-mean-centers, the authors' pose_center predwmaskmean)"
    commands:
      - python scripts/train.py --model se3posenet --data data/baxter_r08_s30 --config cpu_servo --mask-mean-centers --out runs/ablation/r16_mask_mean_centers
      - python scripts/servo.py --checkpoint runs/ablation/r16_mask_mean_centers/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r16_mask_mean_centers/servo_poses
      - python scripts/evaluate_flow.py --checkpoint runs/ablation/r16_mask_mean_centers/checkpoints/best.pt --data data/baxter_r08_s30 --split val --pairs 64 --pose-geometry --json runs/ablation/r16_mask_mean_centers/geometry.json
    train_run: runs/ablation/r16_mask_mean_centers
    servo_run: runs/ablation/r16_mask_mean_centers/servo_poses
    geometry: runs/ablation/r16_mask_mean_centers/geometry.json
  - name: poses on their masks' mean points, 9000 iterations
    change: "the row above resumed to 9000 iterations (the sharpening schedule kept at 4500 iterations a stretch)"
    commands:
      - cp -r runs/ablation/r16_mask_mean_centers runs/ablation/r17_mask_mean_long
      - python scripts/train.py --model se3posenet --data data/baxter_r08_s30 --config cpu_servo --mask-mean-centers --iterations 9000 --schedule-iterations 4500 --resume --out runs/ablation/r17_mask_mean_long
      - python scripts/servo.py --checkpoint runs/ablation/r17_mask_mean_long/checkpoints/last.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r17_mask_mean_long/servo_poses
      - python scripts/evaluate_flow.py --checkpoint runs/ablation/r17_mask_mean_long/checkpoints/last.pt --data data/baxter_r08_s30 --split val --pairs 64 --pose-geometry --json runs/ablation/r17_mask_mean_long/geometry.json
    train_run: runs/ablation/r17_mask_mean_long
    servo_run: runs/ablation/r17_mask_mean_long/servo_poses
    geometry: runs/ablation/r17_mask_mean_long/geometry.json
  - name: poses on their masks' mean points, wrist-biased data
    change: "mask-mean centres on the wrist-biased data (w0 and w1 three times as often; two changes: the mask-mean and wrist-biased rows are its references)"
    commands:
      - python scripts/train.py --model se3posenet --data data/baxter_r08_s30_w0w1x3 --config cpu_servo --mask-mean-centers --out runs/ablation/r18_mask_mean_wrist_data
      - python scripts/servo.py --checkpoint runs/ablation/r18_mask_mean_wrist_data/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r18_mask_mean_wrist_data/servo_poses
      - python scripts/evaluate_flow.py --checkpoint runs/ablation/r18_mask_mean_wrist_data/checkpoints/best.pt --data data/baxter_r08_s30 --split val --pairs 64 --pose-geometry --json runs/ablation/r18_mask_mean_wrist_data/geometry.json
    train_run: runs/ablation/r18_mask_mean_wrist_data
    servo_run: runs/ablation/r18_mask_mean_wrist_data/servo_poses
    geometry: runs/ablation/r18_mask_mean_wrist_data/geometry.json
  - name: poses exactly on their masks' mean points
    change: "each pose's translation is its mask's mean point, no predicted offset (--mask-mean-centers --no-center-offsets): a local delta then turns a part about its own centroid"
    commands:
      - python scripts/train.py --model se3posenet --data data/baxter_r08_s30 --config cpu_servo --mask-mean-centers --no-center-offsets --out runs/ablation/r19_mask_mean_exact
      - python scripts/servo.py --checkpoint runs/ablation/r19_mask_mean_exact/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r19_mask_mean_exact/servo_poses
      - python scripts/evaluate_flow.py --checkpoint runs/ablation/r19_mask_mean_exact/checkpoints/best.pt --data data/baxter_r08_s30 --split val --pairs 64 --pose-geometry --json runs/ablation/r19_mask_mean_exact/geometry.json
    train_run: runs/ablation/r19_mask_mean_exact
    servo_run: runs/ablation/r19_mask_mean_exact/servo_poses
    geometry: runs/ablation/r19_mask_mean_exact/geometry.json
  - name: poses exactly on their masks' mean points, centred link flow loss
    change: "the exact mask-mean row with each link's flow less its mean also fitted, every link alike, weight 0.1 (--link-flow-weight 0.1 --link-flow-centred: each link's turn about its centroid in the loss; ours)"
    commands:
    - python scripts/train.py --model se3posenet --data data/baxter_r08_s30 --config cpu_servo --mask-mean-centers --no-center-offsets --link-flow-weight 0.1 --link-flow-centred --out runs/ablation/r24_mask_mean_exact_centred_link
    - python scripts/servo.py --checkpoint runs/ablation/r24_mask_mean_exact_centred_link/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r24_mask_mean_exact_centred_link/servo_poses
    train_run: runs/ablation/r24_mask_mean_exact_centred_link
    servo_run: runs/ablation/r24_mask_mean_exact_centred_link/servo_poses
  - name: poses exactly on their masks' mean points, weak centred link flow loss
    change: "the exact mask-mean row with each link's flow less its mean also fitted, every link alike, weight 0.02 (--link-flow-weight 0.02 --link-flow-centred: each link's turn about its centroid in the loss; ours)"
    commands:
    - python scripts/train.py --model se3posenet --data data/baxter_r08_s30 --config cpu_servo --mask-mean-centers --no-center-offsets --link-flow-weight 0.02 --link-flow-centred --out runs/ablation/r25_mask_mean_exact_centred_link_weak
    - python scripts/servo.py --checkpoint runs/ablation/r25_mask_mean_exact_centred_link_weak/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r25_mask_mean_exact_centred_link_weak/servo_poses
    train_run: runs/ablation/r25_mask_mean_exact_centred_link_weak
    servo_run: runs/ablation/r25_mask_mean_exact_centred_link_weak/servo_poses
  - name: poses exactly on their masks' mean points, pairs 0.133 s apart
    change: "the exact mask-mean row trained on pairs four frames apart (k = 4, 0.133 s; the same 20,010 frames, generated with --k 4): each pair's turns twice as large against the same pixel noise, near the thesis's 0.15 s (validation flow MSE is over the longer horizon, so not comparable with the other rows')"
    commands:
    - python scripts/generate_data.py --scenario baxter --frames 20000 --joint-range 0.8 --sequence-frames 30 --k 4 --seed 0 --workers 2 --out data/baxter_r08_s30_k4
    - python scripts/train.py --model se3posenet --data data/baxter_r08_s30_k4 --config cpu_servo --mask-mean-centers --no-center-offsets --out runs/ablation/r26_mask_mean_exact_k4
    - python scripts/servo.py --checkpoint runs/ablation/r26_mask_mean_exact_k4/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r26_mask_mean_exact_k4/servo_poses
    - python scripts/evaluate_flow.py --checkpoint runs/ablation/r26_mask_mean_exact_k4/checkpoints/best.pt --data data/baxter_r08_s30_k4 --split val --pairs 64 --pose-geometry --json runs/ablation/r26_mask_mean_exact_k4/geometry.json
    train_run: runs/ablation/r26_mask_mean_exact_k4
    servo_run: runs/ablation/r26_mask_mean_exact_k4/servo_poses
    geometry: runs/ablation/r26_mask_mean_exact_k4/geometry.json
  - name: poses exactly on their masks' mean points, width 32
    change: "the exact mask-mean row at the thesis's width (first conv 32 channels, the others scaled with it, against 12): 7× the convolutions' work, one change"
    commands:
    - python scripts/train.py --model se3posenet --data data/baxter_r08_s30 --config cpu_servo --mask-mean-centers --no-center-offsets --width 32 --out runs/ablation/r27_mask_mean_exact_width32
    - python scripts/servo.py --checkpoint runs/ablation/r27_mask_mean_exact_width32/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r27_mask_mean_exact_width32/servo_poses
    - python scripts/evaluate_flow.py --checkpoint runs/ablation/r27_mask_mean_exact_width32/checkpoints/best.pt --data data/baxter_r08_s30 --split val --pairs 64 --pose-geometry --json runs/ablation/r27_mask_mean_exact_width32/geometry.json
    train_run: runs/ablation/r27_mask_mean_exact_width32
    servo_run: runs/ablation/r27_mask_mean_exact_width32/servo_poses
    geometry: runs/ablation/r27_mask_mean_exact_width32/geometry.json
  - name: poses exactly on their masks' mean points, five times the data
    change: "the exact mask-mean row on 100,020 frames of the same generator and seed (its first 667 sequences byte-identical to the 20,010 frames') for the same 4,500 iterations of 16: 0.96 passes over its 74,928 training pairs (against 4.7 over 15,400): the data part of the thesis's scale (800K frames), one change"
    commands:
    - python scripts/generate_data.py --scenario baxter --frames 100000 --joint-range 0.8 --sequence-frames 30 --seed 0 --workers 2 --out data/baxter_r08_s30_100k
    - python scripts/train.py --model se3posenet --data data/baxter_r08_s30_100k --config cpu_servo --mask-mean-centers --no-center-offsets --out runs/ablation/r28_mask_mean_exact_100k
    - python scripts/servo.py --checkpoint runs/ablation/r28_mask_mean_exact_100k/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r28_mask_mean_exact_100k/servo_poses
    - python scripts/evaluate_flow.py --checkpoint runs/ablation/r28_mask_mean_exact_100k/checkpoints/best.pt --data data/baxter_r08_s30 --split val --pairs 64 --pose-geometry --json runs/ablation/r28_mask_mean_exact_100k/geometry.json
    train_run: runs/ablation/r28_mask_mean_exact_100k
    servo_run: runs/ablation/r28_mask_mean_exact_100k/servo_poses
    geometry: runs/ablation/r28_mask_mean_exact_100k/geometry.json
  - name: poses exactly on their masks' mean points, width 32 and five times the data
    change: "the exact mask-mean row at the thesis's width on the 100,020-frame set, the same 4,500 iterations: the two rows above together, two parts of the thesis's scale at once"
    commands:
    - python scripts/train.py --model se3posenet --data data/baxter_r08_s30_100k --config cpu_servo --mask-mean-centers --no-center-offsets --width 32 --out runs/ablation/r29_mask_mean_exact_width32_100k
    - python scripts/servo.py --checkpoint runs/ablation/r29_mask_mean_exact_width32_100k/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r29_mask_mean_exact_width32_100k/servo_poses
    - python scripts/evaluate_flow.py --checkpoint runs/ablation/r29_mask_mean_exact_width32_100k/checkpoints/best.pt --data data/baxter_r08_s30 --split val --pairs 64 --pose-geometry --json runs/ablation/r29_mask_mean_exact_width32_100k/geometry.json
    train_run: runs/ablation/r29_mask_mean_exact_width32_100k
    servo_run: runs/ablation/r29_mask_mean_exact_width32_100k/servo_poses
    geometry: runs/ablation/r29_mask_mean_exact_width32_100k/geometry.json
  - name: poses exactly on their masks' mean points, tasks of seed 1
    change: "the exact mask-mean model (60×80) on the 11 benchmark tasks of seed 1"
    commands:
      - python scripts/servo.py --checkpoint runs/ablation/r19_mask_mean_exact/checkpoints/best.pt --tasks 11 --seed 1 --controller gn bp --space poses --controlled-joints 6 --out runs/ablation/r19_mask_mean_exact/servo_poses_seed1
    train_run: runs/ablation/r19_mask_mean_exact
    servo_run: runs/ablation/r19_mask_mean_exact/servo_poses_seed1
  - name: poses exactly on their masks' mean points, tasks of seed 2
    change: "the same model on the 11 benchmark tasks of seed 2"
    commands:
      - python scripts/servo.py --checkpoint runs/ablation/r19_mask_mean_exact/checkpoints/best.pt --tasks 11 --seed 2 --controller gn bp --space poses --controlled-joints 6 --out runs/ablation/r19_mask_mean_exact/servo_poses_seed2
    train_run: runs/ablation/r19_mask_mean_exact
    servo_run: runs/ablation/r19_mask_mean_exact/servo_poses_seed2
  - name: poses exactly on their masks' mean points, 120×160
    change: "the mask-mean-exact recipe at 120×160 (four times the points; one change against that row)"
    commands:
      - python scripts/train.py --model se3posenet --data data/baxter_r08_s30 --config cpu_servo --mask-mean-centers --no-center-offsets --resolution 120 160 --out runs/ablation/r20_mask_mean_exact_120x160
      - python scripts/servo.py --checkpoint runs/ablation/r20_mask_mean_exact_120x160/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r20_mask_mean_exact_120x160/servo_poses
      - python scripts/evaluate_flow.py --checkpoint runs/ablation/r20_mask_mean_exact_120x160/checkpoints/best.pt --data data/baxter_r08_s30 --split val --pairs 64 --pose-geometry --json runs/ablation/r20_mask_mean_exact_120x160/geometry.json
    train_run: runs/ablation/r20_mask_mean_exact_120x160
    servo_run: runs/ablation/r20_mask_mean_exact_120x160/servo_poses
    geometry: runs/ablation/r20_mask_mean_exact_120x160/geometry.json
  - name: "poses exactly on their masks' mean points: camera 10 cm forward"
    change: "Table 3.2's perturbation camera_forward (seed 0), the same model"
    commands:
      - python scripts/servo.py --checkpoint runs/ablation/r19_mask_mean_exact/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --perturbation camera_forward camera_left camera_right occlusion distractor depth_noise --out runs/ablation/r19_mask_mean_exact/servo_poses_perturbed
    train_run: runs/ablation/r19_mask_mean_exact
    servo_run: runs/ablation/r19_mask_mean_exact/servo_poses_perturbed
    perturbation: camera_forward
  - name: "poses exactly on their masks' mean points: camera turned 10° left"
    change: "Table 3.2's perturbation camera_left (seed 0), the same model"
    commands:
      - (the command of the camera-forward row)
    train_run: runs/ablation/r19_mask_mean_exact
    servo_run: runs/ablation/r19_mask_mean_exact/servo_poses_perturbed
    perturbation: camera_left
  - name: "poses exactly on their masks' mean points: camera turned 10° right"
    change: "Table 3.2's perturbation camera_right (seed 0), the same model"
    commands:
      - (the command of the camera-forward row)
    train_run: runs/ablation/r19_mask_mean_exact
    servo_run: runs/ablation/r19_mask_mean_exact/servo_poses_perturbed
    perturbation: camera_right
  - name: "poses exactly on their masks' mean points: an occluding block"
    change: "Table 3.2's perturbation occlusion (seed 0), the same model"
    commands:
      - (the command of the camera-forward row)
    train_run: runs/ablation/r19_mask_mean_exact
    servo_run: runs/ablation/r19_mask_mean_exact/servo_poses_perturbed
    perturbation: occlusion
  - name: "poses exactly on their masks' mean points: a distractor object"
    change: "Table 3.2's perturbation distractor (seed 0), the same model"
    commands:
      - (the command of the camera-forward row)
    train_run: runs/ablation/r19_mask_mean_exact
    servo_run: runs/ablation/r19_mask_mean_exact/servo_poses_perturbed
    perturbation: distractor
  - name: "poses exactly on their masks' mean points: depth noise"
    change: "Table 3.2's perturbation depth_noise (seed 0), the same model"
    commands:
      - (the command of the camera-forward row)
    train_run: runs/ablation/r19_mask_mean_exact
    servo_run: runs/ablation/r19_mask_mean_exact/servo_poses_perturbed
    perturbation: depth_noise
  - name: poses exactly on their masks' mean points, 120×160, tasks of seed 1
    change: "the 120×160 model on the 11 benchmark tasks of seed 1"
    commands:
      - python scripts/servo.py --checkpoint runs/ablation/r20_mask_mean_exact_120x160/checkpoints/best.pt --tasks 11 --seed 1 --controller gn bp --space poses --controlled-joints 6 --out runs/ablation/r20_mask_mean_exact_120x160/servo_poses_seed1
    train_run: runs/ablation/r20_mask_mean_exact_120x160
    servo_run: runs/ablation/r20_mask_mean_exact_120x160/servo_poses_seed1
  - name: poses exactly on their masks' mean points, 120×160, tasks of seed 2
    change: "the 120×160 model on the 11 benchmark tasks of seed 2"
    commands:
      - python scripts/servo.py --checkpoint runs/ablation/r20_mask_mean_exact_120x160/checkpoints/best.pt --tasks 11 --seed 2 --controller gn bp --space poses --controlled-joints 6 --out runs/ablation/r20_mask_mean_exact_120x160/servo_poses_seed2
    train_run: runs/ablation/r20_mask_mean_exact_120x160
    servo_run: runs/ablation/r20_mask_mean_exact_120x160/servo_poses_seed2
  - name: baseline, step rule
    change: the baseline (the cpu_servo recipe), seed 0
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r0_baseline/checkpoints/best.pt --tasks 11 --seed 0 --controller gn --space poses --controlled-joints 6 --speed step --out runs/ablation/r0_baseline/servo_poses_step
    train_run: runs/ablation/r0_baseline
    servo_run: runs/ablation/r0_baseline/servo_poses_step
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: +JA, step rule
    change: +JA, seed 0
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r1_ja/checkpoints/best.pt --tasks 11 --seed 0 --controller gn --space poses --controlled-joints 6 --speed step --out runs/ablation/r1_ja/servo_poses_step
    train_run: runs/ablation/r1_ja
    servo_run: runs/ablation/r1_ja/servo_poses_step
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: poses on their masks' mean points, step rule, seed 0
    change: mask-mean centres with offsets (60×80), tasks of seed 0
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r16_mask_mean_centers/checkpoints/best.pt --tasks 11 --seed 0 --controller gn --space poses --controlled-joints 6 --speed step --out runs/ablation/r16_mask_mean_centers/servo_poses_step
    train_run: runs/ablation/r16_mask_mean_centers
    servo_run: runs/ablation/r16_mask_mean_centers/servo_poses_step
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: poses on their masks' mean points, step rule, seed 1
    change: mask-mean centres with offsets (60×80), tasks of seed 1
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r16_mask_mean_centers/checkpoints/best.pt --tasks 11 --seed 1 --controller gn --space poses --controlled-joints 6 --speed step --out runs/ablation/r16_mask_mean_centers/servo_poses_step_seed1
    train_run: runs/ablation/r16_mask_mean_centers
    servo_run: runs/ablation/r16_mask_mean_centers/servo_poses_step_seed1
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: poses on their masks' mean points, step rule, seed 2
    change: mask-mean centres with offsets (60×80), tasks of seed 2
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r16_mask_mean_centers/checkpoints/best.pt --tasks 11 --seed 2 --controller gn --space poses --controlled-joints 6 --speed step --out runs/ablation/r16_mask_mean_centers/servo_poses_step_seed2
    train_run: runs/ablation/r16_mask_mean_centers
    servo_run: runs/ablation/r16_mask_mean_centers/servo_poses_step_seed2
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: poses on their masks' mean points, 9000 iterations, step rule
    change: the row above trained twice as long, seed 0
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r17_mask_mean_long/checkpoints/best.pt --tasks 11 --seed 0 --controller gn --space poses --controlled-joints 6 --speed step --out runs/ablation/r17_mask_mean_long/servo_poses_step
    train_run: runs/ablation/r17_mask_mean_long
    servo_run: runs/ablation/r17_mask_mean_long/servo_poses_step
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: poses on their masks' mean points, wrist-biased data, step rule
    change: mask-mean centres on the wrist-biased data, seed 0
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r18_mask_mean_wrist_data/checkpoints/best.pt --tasks 11 --seed 0 --controller gn --space poses --controlled-joints 6 --speed step --out runs/ablation/r18_mask_mean_wrist_data/servo_poses_step
    train_run: runs/ablation/r18_mask_mean_wrist_data
    servo_run: runs/ablation/r18_mask_mean_wrist_data/servo_poses_step
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: poses exactly on their masks' mean points, step rule, seed 0
    change: exact mask-mean centres (60×80), tasks of seed 0
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r19_mask_mean_exact/checkpoints/best.pt --tasks 11 --seed 0 --controller gn --space poses --controlled-joints 6 --speed step --out runs/ablation/r19_mask_mean_exact/servo_poses_step
    train_run: runs/ablation/r19_mask_mean_exact
    servo_run: runs/ablation/r19_mask_mean_exact/servo_poses_step
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: poses exactly on their masks' mean points, step rule, seed 1
    change: exact mask-mean centres (60×80), tasks of seed 1
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r19_mask_mean_exact/checkpoints/best.pt --tasks 11 --seed 1 --controller gn --space poses --controlled-joints 6 --speed step --out runs/ablation/r19_mask_mean_exact/servo_poses_step_seed1
    train_run: runs/ablation/r19_mask_mean_exact
    servo_run: runs/ablation/r19_mask_mean_exact/servo_poses_step_seed1
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: poses exactly on their masks' mean points, step rule, seed 2
    change: exact mask-mean centres (60×80), tasks of seed 2
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r19_mask_mean_exact/checkpoints/best.pt --tasks 11 --seed 2 --controller gn --space poses --controlled-joints 6 --speed step --out runs/ablation/r19_mask_mean_exact/servo_poses_step_seed2
    train_run: runs/ablation/r19_mask_mean_exact
    servo_run: runs/ablation/r19_mask_mean_exact/servo_poses_step_seed2
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: poses exactly on their masks' mean points, pairs 0.133 s apart, step rule, seed 0
    change: exact mask-mean centres (60×80) trained on pairs 0.133 s apart, tasks of seed 0
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r26_mask_mean_exact_k4/checkpoints/best.pt --tasks 11 --seed 0 --controller gn --space poses --controlled-joints 6 --speed step --out runs/ablation/r26_mask_mean_exact_k4/servo_poses_step
    train_run: runs/ablation/r26_mask_mean_exact_k4
    servo_run: runs/ablation/r26_mask_mean_exact_k4/servo_poses_step
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: poses exactly on their masks' mean points, width 32, step rule, seed 0
    change: exact mask-mean centres (60×80) at width 32, tasks of seed 0
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r27_mask_mean_exact_width32/checkpoints/best.pt --tasks 11 --seed 0 --controller gn --space poses --controlled-joints 6 --speed step --out runs/ablation/r27_mask_mean_exact_width32/servo_poses_step
    train_run: runs/ablation/r27_mask_mean_exact_width32
    servo_run: runs/ablation/r27_mask_mean_exact_width32/servo_poses_step
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: poses exactly on their masks' mean points, five times the data, step rule, seed 0
    change: exact mask-mean centres (60×80) trained on the 100,020-frame set, tasks of seed 0
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r28_mask_mean_exact_100k/checkpoints/best.pt --tasks 11 --seed 0 --controller gn --space poses --controlled-joints 6 --speed step --out runs/ablation/r28_mask_mean_exact_100k/servo_poses_step
    train_run: runs/ablation/r28_mask_mean_exact_100k
    servo_run: runs/ablation/r28_mask_mean_exact_100k/servo_poses_step
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: poses exactly on their masks' mean points, width 32 and five times the data, step rule, seed 0
    change: exact mask-mean centres (60×80) at width 32 trained on the 100,020-frame set, tasks of seed 0
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r29_mask_mean_exact_width32_100k/checkpoints/best.pt --tasks 11 --seed 0 --controller gn --space poses --controlled-joints 6 --speed step --out runs/ablation/r29_mask_mean_exact_width32_100k/servo_poses_step
    train_run: runs/ablation/r29_mask_mean_exact_width32_100k
    servo_run: runs/ablation/r29_mask_mean_exact_width32_100k/servo_poses_step
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: poses exactly on their masks' mean points, 120×160, step rule, seed 0
    change: exact mask-mean centres at 120×160 (the shipped se3posenet_posespace_cpu.pt), tasks of seed 0
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r20_mask_mean_exact_120x160/checkpoints/best.pt --tasks 11 --seed 0 --controller gn --space poses --controlled-joints 6 --speed step --out runs/ablation/r20_mask_mean_exact_120x160/servo_poses_step
    train_run: runs/ablation/r20_mask_mean_exact_120x160
    servo_run: runs/ablation/r20_mask_mean_exact_120x160/servo_poses_step
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: poses exactly on their masks' mean points, 120×160, +JA, step rule, seed 0
    change: the shipped model's recipe with the joint angles into the encoder (se3posenet_ja, the thesis's +JA; one change against the row above), Gauss-Newton with the step rule, backprop with the decaying speed, tasks of seed 0
    commands:
    - python scripts/train.py --model se3posenet_ja --data data/baxter_r08_s30 --config cpu_servo --mask-mean-centers --no-center-offsets --resolution 120 160 --out runs/ablation/r23_mask_mean_exact_120x160_ja
    - python scripts/servo.py --checkpoint runs/ablation/r23_mask_mean_exact_120x160_ja/checkpoints/best.pt --tasks 11 --seed 0 --space poses --controller gn --speed step --controlled-joints 6 --sensitivity --out runs/ablation/r23_mask_mean_exact_120x160_ja/servo_poses_step
    - python scripts/servo.py --checkpoint runs/ablation/r23_mask_mean_exact_120x160_ja/checkpoints/best.pt --tasks 11 --seed 0 --space poses --controller bp --controlled-joints 6 --out runs/ablation/r23_mask_mean_exact_120x160_ja/servo_poses_bp
    train_run: runs/ablation/r23_mask_mean_exact_120x160_ja
    servo_run: runs/ablation/r23_mask_mean_exact_120x160_ja/servo_poses_step
    bp_run: runs/ablation/r23_mask_mean_exact_120x160_ja/servo_poses_bp
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: poses exactly on their masks' mean points, 120×160, step rule, seed 1
    change: exact mask-mean centres at 120×160 (the shipped se3posenet_posespace_cpu.pt), tasks of seed 1
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r20_mask_mean_exact_120x160/checkpoints/best.pt --tasks 11 --seed 1 --controller gn --space poses --controlled-joints 6 --speed step --out runs/ablation/r20_mask_mean_exact_120x160/servo_poses_step_seed1
    train_run: runs/ablation/r20_mask_mean_exact_120x160
    servo_run: runs/ablation/r20_mask_mean_exact_120x160/servo_poses_step_seed1
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: poses exactly on their masks' mean points, 120×160, step rule, seed 2
    change: exact mask-mean centres at 120×160 (the shipped se3posenet_posespace_cpu.pt), tasks of seed 2
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r20_mask_mean_exact_120x160/checkpoints/best.pt --tasks 11 --seed 2 --controller gn --space poses --controlled-joints 6 --speed step --out runs/ablation/r20_mask_mean_exact_120x160/servo_poses_step_seed2
    train_run: runs/ablation/r20_mask_mean_exact_120x160
    servo_run: runs/ablation/r20_mask_mean_exact_120x160/servo_poses_step_seed2
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: '120×160, step rule: camera 10 cm forward'
    change: Table 3.2's perturbation camera_forward (seed 0), the shipped pose-space model
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r20_mask_mean_exact_120x160/checkpoints/best.pt --tasks 11 --seed 0 --controller gn --space poses --controlled-joints 6 --speed step --perturbation camera_forward camera_left camera_right --out runs/ablation/r20_mask_mean_exact_120x160/servo_poses_step_perturbed_a
    train_run: runs/ablation/r20_mask_mean_exact_120x160
    servo_run: runs/ablation/r20_mask_mean_exact_120x160/servo_poses_step_perturbed_a
    group: 'Table 3.2''s perturbations in pose space: the shipped model, Gauss-Newton with --speed step'
    perturbation: camera_forward
  - name: '120×160, step rule: camera turned 10° left'
    change: Table 3.2's perturbation camera_left (seed 0), the shipped pose-space model
    commands:
    - (the command of the camera-forward row of this table)
    train_run: runs/ablation/r20_mask_mean_exact_120x160
    servo_run: runs/ablation/r20_mask_mean_exact_120x160/servo_poses_step_perturbed_a
    group: 'Table 3.2''s perturbations in pose space: the shipped model, Gauss-Newton with --speed step'
    perturbation: camera_left
  - name: '120×160, step rule: camera turned 10° right'
    change: Table 3.2's perturbation camera_right (seed 0), the shipped pose-space model
    commands:
    - (the command of the camera-forward row of this table)
    train_run: runs/ablation/r20_mask_mean_exact_120x160
    servo_run: runs/ablation/r20_mask_mean_exact_120x160/servo_poses_step_perturbed_a
    group: 'Table 3.2''s perturbations in pose space: the shipped model, Gauss-Newton with --speed step'
    perturbation: camera_right
  - name: '120×160, step rule: an occluding block'
    change: Table 3.2's perturbation occlusion (seed 0), the shipped pose-space model
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r20_mask_mean_exact_120x160/checkpoints/best.pt --tasks 11 --seed 0 --controller gn --space poses --controlled-joints 6 --speed step --perturbation occlusion distractor depth_noise --out runs/ablation/r20_mask_mean_exact_120x160/servo_poses_step_perturbed_b
    train_run: runs/ablation/r20_mask_mean_exact_120x160
    servo_run: runs/ablation/r20_mask_mean_exact_120x160/servo_poses_step_perturbed_b
    group: 'Table 3.2''s perturbations in pose space: the shipped model, Gauss-Newton with --speed step'
    perturbation: occlusion
  - name: '120×160, step rule: a distractor object'
    change: Table 3.2's perturbation distractor (seed 0), the shipped pose-space model
    commands:
    - (the command of the occlusion row of this table)
    train_run: runs/ablation/r20_mask_mean_exact_120x160
    servo_run: runs/ablation/r20_mask_mean_exact_120x160/servo_poses_step_perturbed_b
    group: 'Table 3.2''s perturbations in pose space: the shipped model, Gauss-Newton with --speed step'
    perturbation: distractor
  - name: '120×160, step rule: depth noise'
    change: Table 3.2's perturbation depth_noise (seed 0), the shipped pose-space model
    commands:
    - (the command of the occlusion row of this table)
    train_run: runs/ablation/r20_mask_mean_exact_120x160
    servo_run: runs/ablation/r20_mask_mean_exact_120x160/servo_poses_step_perturbed_b
    group: 'Table 3.2''s perturbations in pose space: the shipped model, Gauss-Newton with --speed step'
    perturbation: depth_noise
  - name: 120×160, constant speed
    change: 'u_max along the direction throughout (--decay-fraction 1e-6: the decay never starts), seed 0'
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r20_mask_mean_exact_120x160/checkpoints/best.pt --tasks 11 --seed 0 --controller gn --space poses --controlled-joints 6 --decay-fraction 1e-6 --out runs/ablation/r20_mask_mean_exact_120x160/servo_poses_const
    train_run: runs/ablation/r20_mask_mean_exact_120x160
    servo_run: runs/ablation/r20_mask_mean_exact_120x160/servo_poses_const
    group: The speed rule on the shipped model (seed 0)
  - name: 120×160, backprop, decay below 0.05
    change: backprop's speed decaying only once the residual is below 0.05 of its initial (default 0.25), seed 0
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r20_mask_mean_exact_120x160/checkpoints/best.pt --tasks 11 --seed 0 --controller bp --space poses --controlled-joints 6 --decay-fraction 0.05 --out runs/ablation/r20_mask_mean_exact_120x160/servo_poses_bp_decay05
    train_run: runs/ablation/r20_mask_mean_exact_120x160
    servo_run: runs/ablation/r20_mask_mean_exact_120x160/servo_poses_bp_decay05
    group: The speed rule on the shipped model (seed 0)
  - name: 120×160, backprop, decay below 0.01
    change: backprop's speed decaying only once the residual is below 0.01 of its initial (default 0.25), seed 0
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r20_mask_mean_exact_120x160/checkpoints/best.pt --tasks 11 --seed 0 --controller bp --space poses --controlled-joints 6 --decay-fraction 0.01 --out runs/ablation/r20_mask_mean_exact_120x160/servo_poses_bp_decay01
    train_run: runs/ablation/r20_mask_mean_exact_120x160
    servo_run: runs/ablation/r20_mask_mean_exact_120x160/servo_poses_bp_decay01
    group: The speed rule on the shipped model (seed 0)
  - name: poses exactly on their masks' mean points, 240×320
    change: 'the 120×160 model folded by 2 to take 240×320 clouds (its first conv reading the pixel of each 2×2 block that subsampling keeps), then fine-tuned at 240×320 on 3000 training pairs to 6750 iterations (lr 3e-4): the thesis''s resolution (one change against the 120×160 row)'
    commands:
    - python scripts/export_checkpoint.py runs/ablation/r20_mask_mean_exact_120x160/checkpoints/best.pt runs/ablation/r21_mask_mean_exact_240x320_fold2/checkpoints/last.pt --input-fold 2
    - python scripts/train.py --model se3posenet --data data/baxter_r08_s30 --config cpu_servo --mask-mean-centers --no-center-offsets --resolution 240 320 --input-fold 2 --iterations 6750 --schedule-iterations 6750 --anneal-iterations 450 --learning-rate 3e-4 --train-pairs 3000 --resume --out runs/ablation/r21_mask_mean_exact_240x320_fold2
    - python scripts/servo.py --checkpoint runs/ablation/r21_mask_mean_exact_240x320_fold2/checkpoints/best.pt --tasks 11 --seed 0 --controller gn bp --space poses --controlled-joints 6 --sensitivity --out runs/ablation/r21_mask_mean_exact_240x320_fold2/servo_poses
    - python scripts/evaluate_flow.py --checkpoint runs/ablation/r21_mask_mean_exact_240x320_fold2/checkpoints/best.pt --data data/baxter_r08_s30 --split val --pairs 64 --pose-geometry --json runs/ablation/r21_mask_mean_exact_240x320_fold2/geometry.json
    train_run: runs/ablation/r21_mask_mean_exact_240x320_fold2
    servo_run: runs/ablation/r21_mask_mean_exact_240x320_fold2/servo_poses
    geometry: runs/ablation/r21_mask_mean_exact_240x320_fold2/geometry.json
  - name: poses exactly on their masks' mean points, 240×320, step rule, seed 0
    change: the 240×320 fine-tune, tasks of seed 0
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r21_mask_mean_exact_240x320_fold2/checkpoints/best.pt --tasks 11 --seed 0 --controller gn --space poses --controlled-joints 6 --speed step --out runs/ablation/r21_mask_mean_exact_240x320_fold2/servo_poses_step
    train_run: runs/ablation/r21_mask_mean_exact_240x320_fold2
    servo_run: runs/ablation/r21_mask_mean_exact_240x320_fold2/servo_poses_step
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: poses exactly on their masks' mean points, 240×320, step rule, seed 1
    change: the 240×320 fine-tune, tasks of seed 1
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r21_mask_mean_exact_240x320_fold2/checkpoints/best.pt --tasks 11 --seed 1 --controller gn --space poses --controlled-joints 6 --speed step --out runs/ablation/r21_mask_mean_exact_240x320_fold2/servo_poses_step_seed1
    train_run: runs/ablation/r21_mask_mean_exact_240x320_fold2
    servo_run: runs/ablation/r21_mask_mean_exact_240x320_fold2/servo_poses_step_seed1
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: poses exactly on their masks' mean points, 240×320, step rule, seed 2
    change: the 240×320 fine-tune, tasks of seed 2
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r21_mask_mean_exact_240x320_fold2/checkpoints/best.pt --tasks 11 --seed 2 --controller gn --space poses --controlled-joints 6 --speed step --out runs/ablation/r21_mask_mean_exact_240x320_fold2/servo_poses_step_seed2
    train_run: runs/ablation/r21_mask_mean_exact_240x320_fold2
    servo_run: runs/ablation/r21_mask_mean_exact_240x320_fold2/servo_poses_step_seed2
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: poses exactly on their masks' mean points, 120×160, clutter data, step rule, seed 0
    change: 'the 120×160 recipe on the clutter and moved-camera data set (3 static objects, half the sequences from a camera moved by up to 5 cm and 5°: the shipped centroid model''s data), tasks of seed 0'
    commands:
    - python scripts/generate_data.py --scenario baxter --frames 20000 --joint-range 0.8 --sequence-frames 30 --seed 0 --workers 2 --clutter 3 --camera-shift 0.05 --camera-turn 5 --camera-fraction 0.5 --out data/baxter_r08_s30_c3_cam5_half
    - python scripts/train.py --model se3posenet --data data/baxter_r08_s30_c3_cam5_half --config cpu_servo --mask-mean-centers --no-center-offsets --resolution 120 160 --out runs/ablation/r22_mask_mean_exact_120x160_clutter
    - python scripts/servo.py --checkpoint runs/ablation/r22_mask_mean_exact_120x160_clutter/checkpoints/best.pt --tasks 11 --seed 0 --controller gn --space poses --controlled-joints 6 --speed step --sensitivity --out runs/ablation/r22_mask_mean_exact_120x160_clutter/servo_poses_step
    train_run: runs/ablation/r22_mask_mean_exact_120x160_clutter
    servo_run: runs/ablation/r22_mask_mean_exact_120x160_clutter/servo_poses_step
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: poses exactly on their masks' mean points, 120×160, whole bottleneck map, step rule, seed 0
    change: "the 120×160 recipe with the pose head on the whole 4×5 bottleneck map (--pose-grid 4 5, the authors' encoder) instead of the map average-pooled to 3×4; one change against the shipped recipe; tasks of seed 0"
    commands:
    - python scripts/train.py --model se3posenet --data data/baxter_r08_s30 --config cpu_servo --mask-mean-centers --no-center-offsets --resolution 120 160 --pose-grid 4 5 --out runs/ablation/r30_mask_mean_exact_120x160_whole_map
    - python scripts/servo.py --checkpoint runs/ablation/r30_mask_mean_exact_120x160_whole_map/checkpoints/best.pt --tasks 11 --seed 0 --controller gn --space poses --controlled-joints 6 --speed step --sensitivity --out runs/ablation/r30_mask_mean_exact_120x160_whole_map/servo_poses_step
    - python scripts/servo.py --checkpoint runs/ablation/r30_mask_mean_exact_120x160_whole_map/checkpoints/best.pt --tasks 11 --seed 0 --controller bp --space poses --controlled-joints 6 --out runs/ablation/r30_mask_mean_exact_120x160_whole_map/servo_poses_bp
    - python scripts/evaluate_flow.py --checkpoint runs/ablation/r30_mask_mean_exact_120x160_whole_map/checkpoints/best.pt --data data/baxter_r08_s30 --split val --pairs 64 --pose-geometry --json runs/ablation/r30_mask_mean_exact_120x160_whole_map/geometry.json
    train_run: runs/ablation/r30_mask_mean_exact_120x160_whole_map
    servo_run: runs/ablation/r30_mask_mean_exact_120x160_whole_map/servo_poses_step
    bp_run: runs/ablation/r30_mask_mean_exact_120x160_whole_map/servo_poses_bp
    geometry: runs/ablation/r30_mask_mean_exact_120x160_whole_map/geometry.json
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: poses exactly on their masks' mean points, 120×160, whole bottleneck map, step rule, seed 1
    change: the whole-bottleneck pose head at 120×160, tasks of seed 1
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r30_mask_mean_exact_120x160_whole_map/checkpoints/best.pt --tasks 11 --seed 1 --controller gn --space poses --controlled-joints 6 --speed step --out runs/ablation/r30_mask_mean_exact_120x160_whole_map/servo_poses_step_seed1
    train_run: runs/ablation/r30_mask_mean_exact_120x160_whole_map
    servo_run: runs/ablation/r30_mask_mean_exact_120x160_whole_map/servo_poses_step_seed1
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: poses exactly on their masks' mean points, 120×160, whole bottleneck map, step rule, seed 2
    change: the whole-bottleneck pose head at 120×160, tasks of seed 2
    commands:
    - python scripts/servo.py --checkpoint runs/ablation/r30_mask_mean_exact_120x160_whole_map/checkpoints/best.pt --tasks 11 --seed 2 --controller gn --space poses --controlled-joints 6 --speed step --out runs/ablation/r30_mask_mean_exact_120x160_whole_map/servo_poses_step_seed2
    train_run: runs/ablation/r30_mask_mean_exact_120x160_whole_map
    servo_run: runs/ablation/r30_mask_mean_exact_120x160_whole_map/servo_poses_step_seed2
    group: Gauss-Newton commanding its own step (--speed step), the models above
  - name: oracle, Gauss-Newton
    change: "the true link poses and the arm's kinematics in place of the network (a perfect pose space and transition), decaying speed, tasks of seed 0"
    commands:
    - python scripts/servo.py --tasks 11 --seed 0 --controller oracle --controlled-joints 6 --out runs/ablation/oracle_servo
    servo_run: runs/ablation/oracle_servo
    group: The controller and the benchmark on the true link poses (no network)
  - name: oracle, backprop
    change: "the same, with backprop's direction (2 Jᵀ r, J by finite differences of the kinematics), decaying speed"
    commands:
    - python scripts/servo.py --tasks 11 --seed 0 --controller oracle --oracle-method bp --controlled-joints 6 --out runs/ablation/oracle_servo_bp
    servo_run: runs/ablation/oracle_servo_bp
    group: The controller and the benchmark on the true link poses (no network)
