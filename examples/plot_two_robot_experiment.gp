# rangepose: draws Fig. 5a and Fig. 5b of Trawny & Roumeliotis (ICRA 2010)
# from the CSV files of examples/two_robot_experiment (which calls this
# script).
#
#   gnuplot -e "dir='out'" examples/plot_two_robot_experiment.gp
#
# Reads dir/two_robot_fig5b.csv and dir/two_robot_fig5a_*.csv; writes
# dir/two_robot_fig5a.png (one run in robot 1's odometry frame {1}) and
# dir/two_robot_fig5b.png (four panels), 800 x 600. The column numbers follow
# the last "# ..." header line of each CSV file (lines starting with '#' are
# comments to gnuplot).

if (!exists("dir")) dir = "."
fig5b = dir."/two_robot_fig5b.csv"
traj = dir."/two_robot_fig5a_trajectories.csv"
meas = dir."/two_robot_fig5a_measurements.csv"
frames = dir."/two_robot_fig5a_frames.csv"
ellipse = dir."/two_robot_fig5a_ellipse.csv"
area = dir."/two_robot_fig5a_area.csv"

set datafile separator ","
set datafile missing "nan"
set terminal pngcairo size 800,600 font "Sans,8" noenhanced
set style line 1 lc rgb "#000000" lw 1.5 pt 3 ps 0.8   # linear
set style line 2 lc rgb "#c20078" lw 1.5 pt 4 ps 0.7   # SD-WLS pass 1
set style line 3 lc rgb "#ff7f0e" lw 1.5 pt 6 ps 0.7   # two-pass SD-WLS
set style line 4 lc rgb "#1f77b4" lw 1.5 pt 2 ps 0.9   # refined
set style line 5 lc rgb "#d62728" lw 1.5 pt 1 ps 0.9 dt 2  # 3-sigma bound
set style line 6 lc rgb "#2ca02c" lw 1.5 pt 8 ps 0.7
set bars small

# --- Fig. 5b (two_robot_fig5b.csv) ---
# 1 N; 2 trials; 3-6 failures; position error q25/median/q75: 7-9 linear,
# 10-12 sdwls, 13-15 sdwls2, 16-18 refined; heading error: 19-21, 22-24,
# 25-27, 28-30; 31-33 bound_pos; 34-36 bound_ori; 37 with_covariance;
# 38 pct_inside_pos; 39 pct_inside_ori; 40 pct_inside_all.
stats fig5b using 1 nooutput
nmin = STATS_min; nmax = STATS_max
set output dir."/two_robot_fig5b.png"
set multiplot layout 2,2 title "Fig. 5b: error against the number of measurements (median and 25/75 % quantiles over the runs)"
set grid
set xrange [nmin-0.5:nmax+0.5]
set xtics 1
set xlabel "number of measurements N"
set key top right vertical box opaque samplen 2 spacing 1
d = 0.1

set title "(a) position error |p - p_true|"
set ylabel "[m] (log scale)"
set logscale y
set format y "%g"
set yrange [0.01:10]
plot fig5b using ($1-1.5*d):8:7:9 with yerrorbars ls 1 title "linear (N >= 5)", \
     ''    using ($1-0.5*d):11:10:12 with yerrorbars ls 2 title "SD-WLS pass 1", \
     ''    using ($1+0.5*d):14:13:15 with yerrorbars ls 3 title "two-pass SD-WLS", \
     ''    using ($1+1.5*d):17:16:18 with yerrorbars ls 4 title "refined (Ceres)", \
     ''    using 1:32 with linespoints ls 5 title "refined 3-sigma (semi-major axis, median)"

set title "(b) heading error |theta - theta_true|"
set ylabel "[rad] (log scale)"
plot fig5b using ($1-1.5*d):20:19:21 with yerrorbars ls 1 title "linear (N >= 5)", \
     ''    using ($1-0.5*d):23:22:24 with yerrorbars ls 2 title "SD-WLS pass 1", \
     ''    using ($1+0.5*d):26:25:27 with yerrorbars ls 3 title "two-pass SD-WLS", \
     ''    using ($1+1.5*d):29:28:30 with yerrorbars ls 4 title "refined (Ceres)", \
     ''    using 1:35 with linespoints ls 5 title "refined 3-sigma (median)"

set title "(c) truth inside the refined 3-sigma bounds"
set ylabel "[% of runs]"
unset logscale y
set yrange [50:101]
set key bottom right vertical
plot fig5b using 1:38 with linespoints ls 4 title "position in 3-sigma ellipse", \
     ''    using 1:39 with linespoints ls 2 title "heading within 3 sigma", \
     ''    using 1:40 with linespoints ls 6 title "x, y, theta each within 3 sigma"

set title "(d) median error relative to SD-WLS pass 1"
set ylabel "median / median(SD-WLS pass 1)"
set yrange [0.5:6]
set key top left horizontal maxrows 3
plot fig5b using 1:($8/$11) with linespoints ls 1 title "linear, position", \
     ''    using 1:($20/$23) with linespoints ls 1 dt 2 title "linear, heading", \
     ''    using 1:($14/$11) with linespoints ls 3 title "two-pass, position", \
     ''    using 1:($26/$23) with linespoints ls 3 dt 2 title "two-pass, heading", \
     ''    using 1:($17/$11) with linespoints ls 4 title "refined, position", \
     ''    using 1:($29/$23) with linespoints ls 4 dt 2 title "refined, heading"
unset multiplot

# --- Fig. 5a (two_robot_fig5a_*.csv), robot 1's odometry frame {1} ---
# trajectories: 1 t, 2-3 robot 1, 4-5 robot 2; measurements: 1 i, 2 t,
# 3-4 robot 1, 5-6 robot 2, 7 range, 8 true range; frames: 1 frame
# (0 = {1}, 1 = true {2}, 2 = estimated {2}), 2-3 origin, 4 theta,
# 5-6 x axis, 7-8 y axis; ellipse: 1-2; area: 1-2.
reset
set datafile separator ","
set terminal pngcairo size 800,600 font "Sans,8" noenhanced
set output dir."/two_robot_fig5a.png"
stats meas using 1 nooutput
nmeas = int(STATS_max)
set title sprintf("Fig. 5a: one run with %d range measurements, drawn in robot 1's odometry frame {1} (true positions)", nmeas)
set size ratio -1
set grid
set xlabel "x in {1} [m]"
set ylabel "y in {1} [m]"
set key outside bottom center horizontal maxrows 3 box opaque samplen 2 spacing 1.1
set bmargin 8
set style arrow 1 head filled size 0.08,20 lw 2 lc rgb "#7f7f7f"
set style arrow 2 head filled size 0.08,20 lw 2 lc rgb "#2ca02c"
set style arrow 3 head filled size 0.08,20 lw 2 lc rgb "#1f77b4"
plot area using 1:2 with lines lc rgb "#bbbbbb" lw 1 title "4 m x 5 m area", \
     traj using 2:3 with lines lc rgb "#d62728" lw 1.2 title "trajectory robot 1", \
     ''   using 4:5 with lines lc rgb "#9467bd" lw 1.2 title "trajectory robot 2", \
     meas using 3:4:($5-$3):($6-$4) with vectors nohead dt 2 lw 1 lc rgb "#000000" title "range measurements", \
     ''   using 3:4 with points pt 7 ps 0.6 lc rgb "#d62728" notitle, \
     ''   using 5:6 with points pt 7 ps 0.6 lc rgb "#9467bd" notitle, \
     ''   using (($3+$5)/2):(($4+$6)/2):(sprintf("%d", $1)) with labels offset 0.8,0.5 notitle, \
     frames using ($1==0?$2:1/0):3:5:6 with vectors arrowstyle 1 title "frame {1} (x, y axes)", \
     ''     using ($1==0?$2:1/0):3:7:8 with vectors arrowstyle 1 notitle, \
     ''     using ($1==1?$2:1/0):3:5:6 with vectors arrowstyle 2 title "true frame {2}", \
     ''     using ($1==1?$2:1/0):3:7:8 with vectors arrowstyle 2 notitle, \
     ''     using ($1==2?$2:1/0):3:5:6 with vectors arrowstyle 3 title "estimated frame {2} (refined)", \
     ''     using ($1==2?$2:1/0):3:7:8 with vectors arrowstyle 3 notitle, \
     ellipse using 1:2 with lines lc rgb "#1f77b4" lw 1.5 title "3-sigma ellipse of its position"
