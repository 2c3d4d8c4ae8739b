# rangepose: draws Fig. 3 and Fig. 4 of Trawny & Roumeliotis (ICRA 2010) from
# the CSV files of examples/monte_carlo (which calls this script).
#
#   gnuplot -e "fig3='out/monte_carlo_fig3.csv'; fig4='out/monte_carlo_fig4.csv'; outdir='out'" \
#       examples/plot_monte_carlo.gp
#
# Writes outdir/monte_carlo_fig3.png and outdir/monte_carlo_fig4.png (800 x 600,
# four panels each). The column numbers follow the "# sigma,..." header line
# of each CSV file (lines starting with '#' are comments to gnuplot).

if (!exists("fig3")) fig3 = "monte_carlo_fig3.csv"
if (!exists("fig4")) fig4 = "monte_carlo_fig4.csv"
if (!exists("outdir")) outdir = "."

set datafile separator ","
set datafile missing "nan"
set terminal pngcairo size 800,600 font "Sans,8" noenhanced
set grid
set key top left box opaque samplen 2 spacing 1
set logscale x
set format x "%g"
set xlabel "range noise sigma_d [m]"
set style line 1 lc rgb "#d62728" lw 1.5 pt 5 ps 0.6  # linear
set style line 2 lc rgb "#1f77b4" lw 1.5 pt 7 ps 0.6  # SD-WLS
set style line 3 lc rgb "#2ca02c" lw 1.5 pt 9 ps 0.6  # WLS / truth
set style line 4 lc rgb "#9467bd" lw 1.5 pt 11 ps 0.6
set bars small
# Markers of the three curves are shifted a little along x so that their
# 25/75 % bars do not overlap.
dl = 0.94; dr = 1.06
# x range: the sigmas of the run, with a margin.
stats fig3 using 1 nooutput
if (STATS_records == 1) { set xrange [STATS_min/2:STATS_max*2] } \
else { set xrange [STATS_min/1.3:STATS_max*1.3] }

# --- Fig. 3 (monte_carlo_fig3.csv) ---
# 1 sigma; 6-8 pos_linear q25/median/q75; 9-11 pos_sdwls; 12-14 pos_wls;
# 15-17 pos_sdwls_vs_wls; 18-20 ori_linear; 21-23 ori_sdwls; 24-26 ori_wls;
# 27-29 ori_sdwls_vs_wls.
set output outdir."/monte_carlo_fig3.png"
set multiplot layout 2,2 title "Fig. 3: N = 5, R = sigma_d^2 I (median and 25/75 % quantiles)"
set logscale y
set format y "%.0e"

set title "(a) position error w.r.t. ground truth"
set ylabel "[m]"
plot fig3 using ($1*dl):7:6:8 with yerrorlines ls 1 title "linear (Zhou & Roumeliotis)", \
     ''   using 1:10:9:11 with yerrorlines ls 2 title "SD-WLS", \
     ''   using ($1*dr):13:12:14 with yerrorlines ls 3 title "WLS (Ceres)"

set title "(b) position difference SD-WLS vs WLS"
set ylabel "[m]"
plot fig3 using 1:16:15:17 with yerrorlines ls 2 title "|p(SD-WLS) - p(WLS)|"

set title "(c) orientation error w.r.t. ground truth"
set ylabel "[rad]"
plot fig3 using ($1*dl):19:18:20 with yerrorlines ls 1 title "linear (Zhou & Roumeliotis)", \
     ''   using 1:22:21:23 with yerrorlines ls 2 title "SD-WLS", \
     ''   using ($1*dr):25:24:26 with yerrorlines ls 3 title "WLS (Ceres)"

set title "(d) orientation difference SD-WLS vs WLS"
set ylabel "[rad]"
plot fig3 using 1:28:27:29 with yerrorlines ls 2 title "|theta(SD-WLS) - theta(WLS)|"
unset multiplot

# --- Fig. 4 (monte_carlo_fig4.csv) ---
# 1 sigma; linear: 4-6 iterations q25/median/q75, 7 % diverged,
# 8 % inconsistent; sdwls: 10-12, 13, 14; truth: 16-18, 19, 20;
# 21 c(lin)<c(sd), 22 c(sd)<c(lin), 23 c(sd)<c(truth), 24 c(truth)<c(sd).
set output outdir."/monte_carlo_fig4.png"
set multiplot layout 2,2 title "Fig. 4: Gauss-Newton i-WLS seeded by linear, SD-WLS and ground truth"
unset logscale y
set format y "%g"
set yrange [0:*]

set title "(a) iterations to convergence (median, 25/75 %)"
set ylabel "iterations"
plot fig4 using ($1*dl):5:4:6 with yerrorlines ls 1 title "init: linear", \
     ''   using 1:11:10:12 with yerrorlines ls 2 title "init: SD-WLS", \
     ''   using ($1*dr):17:16:18 with yerrorlines ls 3 title "init: ground truth"

set title "(b) diverged (no convergence in the iteration limit)"
set ylabel "[%]"
plot fig4 using 1:7 with linespoints ls 1 title "init: linear", \
     ''   using 1:13 with linespoints ls 2 title "init: SD-WLS", \
     ''   using 1:19 with linespoints ls 3 title "init: ground truth"

set title "(c) inconsistent (error > 3 sigma)"
set ylabel "[% of converged]"
plot fig4 using 1:8 with linespoints ls 1 title "init: linear", \
     ''   using 1:14 with linespoints ls 2 title "init: SD-WLS", \
     ''   using 1:20 with linespoints ls 3 title "init: ground truth"

set title "(d) converged to a lower WLS cost c(.)"
set ylabel "[% of trials]"
plot fig4 using 1:22 with linespoints ls 2 title "c(SD-WLS) < c(linear)", \
     ''   using 1:21 with linespoints ls 1 title "c(linear) < c(SD-WLS)", \
     ''   using 1:23 with linespoints ls 4 title "c(SD-WLS) < c(truth)", \
     ''   using 1:24 with linespoints ls 3 title "c(truth) < c(SD-WLS)"
unset multiplot
