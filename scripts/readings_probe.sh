#!/bin/sh
# A first probe of the readings of the paper (docs/guide/reproduction.md, "Readings
# tried"): each reading alone, from the default, on the kinematic twin, uncalibrated,
# on a 10 x 10 band-aware grid and on Table 2's block (13 w1 x 7 w2, the 23 listed
# cells among them), x seeds 11-13, one process. Writes two results CSVs per reading
# into docs/assets/reproduction/readings/; scripts/readings_probe.py summarises.
set -e
OUT=${OUT:-docs/assets/reproduction/readings}
W1=0.1,0.3,0.6,0.8,1.0,2.5,6.0,7.8,9.5,10.0
W2=0.1,0.2,0.3,0.6,1.0,1.5,2.0,2.2,2.6,3.2
T2W1=7.8,8.6,8.8,9.0,9.1,9.2,9.3,9.4,9.5,9.6,9.8,9.9,10.0
T2W2=2.0,2.1,2.2,2.3,2.4,2.5,2.6
SEEDS=${SEEDS:-3}
sweep() {  # out, w1 values, w2 values, then --set arguments
    out=$1; w1=$2; w2=$3; shift 3
    nice -n 10 swarmphys sweep paper/calibrated_kinematic \
        --param behaviors.avoid_collision.weight=$w1 --param behaviors.move_to_goal.weight=$w2 \
        --seed 11 --seeds $SEEDS --jobs 1 --no-progress --resume --out "$out" "$@"
}
run() {  # name, then --set arguments
    name=$1; shift
    sweep "$OUT/$name.csv" $W1 $W2 "$@"
    sweep "$OUT/table2/$name.csv" $T2W1 $T2W2 "$@"
}
mkdir -p "$OUT/table2"
run default
run falloff_inverse_square --set behaviors.avoid_collision.falloff=inverse_square
run falloff_linear --set behaviors.avoid_collision.falloff=linear
run rays_sum --set behaviors.avoid_collision.rays=sum
run side_obstacles --set behaviors.avoid_collision.side=obstacles
run clip_avoid_collision --set robots.clip=avoid_collision
run clip_move_to_goal --set robots.clip=move_to_goal
run over_unarrived --set leader.over=unarrived
run over_all --set leader.over=all
run on_crash_continue --set collisions.on_crash=continue
