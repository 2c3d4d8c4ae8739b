# One window of team_mrclam (--plot_window): every robot's trajectory in the reference
# robot's frame (estimate: lines; truth from the vertex values: dots) and the
# 3-sigma ellipse of each frame's origin.
#   gnuplot -e "dir='OUT_DIR'; out='docs/team_mrclam.png'" examples/team/plot_team.gp
if (!exists("dir")) dir = "."
if (!exists("out")) out = "team_mrclam.png"
set terminal pngcairo size 900,700 font ",10"
set output out
set size ratio -1
set xlabel "x in robot A's frame (m)"
set ylabel "y (m)"
set key outside right
if (!exists("label")) label = "MRCLAM 6"
set title label.": team estimate (lines), truth (dots), 3-sigma frame ellipses"
names = "A B C D E F G H"
plot for [i=0:4] dir."/team_trajectories.dat" index i using 1:2 with lines lw 2 lc i+1 title "robot ".word(names, i+1), \
     for [i=0:4] dir."/team_trajectories.dat" index i using 3:4 with points pt 7 ps 0.2 lc i+1 notitle, \
     for [i=0:4] dir."/team_ellipses.dat" index i using 1:2 with lines lw 1 dt 2 lc i+1 notitle
