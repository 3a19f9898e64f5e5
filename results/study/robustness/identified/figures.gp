# Regenerate the figures with: gnuplot figures.gp (in this folder)
set terminal svg size 1200,392 dynamic enhanced font 'Sans,11' background rgb 'white'
set datafile separator ','
set grid
set key below
set key off
set termoption noenhanced

set output 'tornado_cost.svg'
set multiplot layout 1,2 title 'Cost on the perturbed plant / cost on the nominal plant, at each end of the box (blue: low end, red: high end)'
set ytics ('R' 0, 'L' 1, 'Jm' 2, 'm1' 3, 'J1' 4, 'f' 5, 'KE' 6, 'K' 7)
set yrange [-0.7:7.7]
set logscale x
set xrange [0.5738900377445071:36922.00795224147]
set xlabel 'cost / nominal cost [1]'
set title 'pi_identified'
plot 'tornado_cost.csv' skip 1 using (($3+$5)/2):($1+0.18):(($3<$5)?$3:$5):(($3<$5)?$5:$3):($1):($1+0.36) with boxxyerror fs solid 0.7 lc rgb '#1f77b4', '' skip 1 using (($4+$5)/2):($1-0.18):(($4<$5)?$4:$5):(($4<$5)?$5:$4):($1-0.36):($1) with boxxyerror fs solid 0.7 lc rgb '#d62728', '' skip 1 using (1):1 with lines dt 2 lc rgb '#444444'
set title 'smc_identified'
plot 'tornado_cost.csv' skip 1 using (($6+$8)/2):($1+0.18):(($6<$8)?$6:$8):(($6<$8)?$8:$6):($1):($1+0.36) with boxxyerror fs solid 0.7 lc rgb '#1f77b4', '' skip 1 using (($7+$8)/2):($1-0.18):(($7<$8)?$7:$8):(($7<$8)?$8:$7):($1-0.36):($1) with boxxyerror fs solid 0.7 lc rgb '#d62728', '' skip 1 using (1):1 with lines dt 2 lc rgb '#444444'
unset multiplot
unset logscale x
set yrange [*:*]
set xrange [*:*]
set ytics autofreq
unset arrow 1
unset xlabel

set output 'tornado_margin.svg'
set multiplot layout 1,2 title 'Spec margin (>= 0: acceptable) at each end of the parameter box, the others nominal (blue: low end, red: high end)'
set ytics ('R' 0, 'L' 1, 'Jm' 2, 'm1' 3, 'J1' 4, 'f' 5, 'KE' 6, 'K' 7)
set yrange [-0.7:7.7]
unset logscale x
set xrange [-2.05:0.47372675473968856]
set xlabel 'spec margin [1]'
set arrow 1 from first 0, graph 0 to first 0, graph 1 nohead dt 3 lw 2 lc rgb '#000000'
set title 'pi_identified'
plot 'tornado_margin.csv' skip 1 using (($3+$5)/2):($1+0.18):(($3<$5)?$3:$5):(($3<$5)?$5:$3):($1):($1+0.36) with boxxyerror fs solid 0.7 lc rgb '#1f77b4', '' skip 1 using (($4+$5)/2):($1-0.18):(($4<$5)?$4:$5):(($4<$5)?$5:$4):($1-0.36):($1) with boxxyerror fs solid 0.7 lc rgb '#d62728', '' skip 1 using (0):1 with lines dt 2 lc rgb '#444444'
set title 'smc_identified'
plot 'tornado_margin.csv' skip 1 using (($6+$8)/2):($1+0.18):(($6<$8)?$6:$8):(($6<$8)?$8:$6):($1):($1+0.36) with boxxyerror fs solid 0.7 lc rgb '#1f77b4', '' skip 1 using (($7+$8)/2):($1-0.18):(($7<$8)?$7:$8):(($7<$8)?$8:$7):($1-0.36):($1) with boxxyerror fs solid 0.7 lc rgb '#d62728', '' skip 1 using (0):1 with lines dt 2 lc rgb '#444444'
unset multiplot
unset logscale x
set yrange [*:*]
set xrange [*:*]
set ytics autofreq
unset arrow 1
unset xlabel

set terminal svg size 1200,700 dynamic enhanced font 'Sans,11' background rgb 'white'
set datafile separator ','
set grid
set key below
set termoption noenhanced
unset title
set output 'distributions.svg'
set key tmargin right horizontal
set format x '%g'
set ylabel 'fraction of draws [1]'
set multiplot layout 2,2 title 'Metric distributions over the Monte Carlo draws (dotted: the spec bound)'
set logscale x
set xlabel 'itae_theta [rad s^2]'
set xrange [*:*]
stats 'dist_itae_theta.csv' skip 1 using 1 nooutput
b_ = 0.0005; lo_ = STATS_min; hi_ = STATS_max
near_ = 1 ? (b_ > lo_ / 3 && b_ < hi_ * 3) : (b_ > lo_ - 0.5 * (hi_ - lo_) && b_ < hi_ + 0.5 * (hi_ - lo_))
if (near_) {
  lo_ = b_ < lo_ ? b_ : lo_; hi_ = b_ > hi_ ? b_ : hi_
  set xrange [1 ? lo_ / 1.1 : lo_ - 0.05 * (hi_ - lo_) : 1 ? hi_ * 1.1 : hi_ + 0.05 * (hi_ - lo_)]
  set arrow 1 from first b_, graph 0 to first b_, graph 1 nohead dt 3 lw 2 lc rgb '#000000'
  unset label 1
} else {
  unset arrow 1
  set label 1 sprintf('spec bound %g rad s^2, off the scale', b_) at graph 0.98, graph 0.92 right
}
plot 'dist_itae_theta.csv' skip 1 using 1:2 with steps lw 2 lc rgb '#1f77b4' title 'pi_identified', 'dist_itae_theta.csv' skip 1 using 1:3 with steps lw 2 lc rgb '#d62728' title 'smc_identified'
set logscale x
set xlabel 'max_abs_e_q [rad]'
set xrange [*:*]
stats 'dist_max_abs_e_q.csv' skip 1 using 1 nooutput
b_ = 0.08; lo_ = STATS_min; hi_ = STATS_max
near_ = 1 ? (b_ > lo_ / 3 && b_ < hi_ * 3) : (b_ > lo_ - 0.5 * (hi_ - lo_) && b_ < hi_ + 0.5 * (hi_ - lo_))
if (near_) {
  lo_ = b_ < lo_ ? b_ : lo_; hi_ = b_ > hi_ ? b_ : hi_
  set xrange [1 ? lo_ / 1.1 : lo_ - 0.05 * (hi_ - lo_) : 1 ? hi_ * 1.1 : hi_ + 0.05 * (hi_ - lo_)]
  set arrow 1 from first b_, graph 0 to first b_, graph 1 nohead dt 3 lw 2 lc rgb '#000000'
  unset label 1
} else {
  unset arrow 1
  set label 1 sprintf('spec bound %g rad, off the scale', b_) at graph 0.98, graph 0.92 right
}
plot 'dist_max_abs_e_q.csv' skip 1 using 1:2 with steps lw 2 lc rgb '#1f77b4' title 'pi_identified', 'dist_max_abs_e_q.csv' skip 1 using 1:3 with steps lw 2 lc rgb '#d62728' title 'smc_identified'
unset logscale x
set xlabel 'peak_current [A]'
set xrange [*:*]
stats 'dist_peak_current.csv' skip 1 using 1 nooutput
b_ = 8; lo_ = STATS_min; hi_ = STATS_max
near_ = 0 ? (b_ > lo_ / 3 && b_ < hi_ * 3) : (b_ > lo_ - 0.5 * (hi_ - lo_) && b_ < hi_ + 0.5 * (hi_ - lo_))
if (near_) {
  lo_ = b_ < lo_ ? b_ : lo_; hi_ = b_ > hi_ ? b_ : hi_
  set xrange [0 ? lo_ / 1.1 : lo_ - 0.05 * (hi_ - lo_) : 0 ? hi_ * 1.1 : hi_ + 0.05 * (hi_ - lo_)]
  set arrow 1 from first b_, graph 0 to first b_, graph 1 nohead dt 3 lw 2 lc rgb '#000000'
  unset label 1
} else {
  unset arrow 1
  set label 1 sprintf('spec bound %g A, off the scale', b_) at graph 0.98, graph 0.92 right
}
plot 'dist_peak_current.csv' skip 1 using 1:2 with steps lw 2 lc rgb '#1f77b4' title 'pi_identified', 'dist_peak_current.csv' skip 1 using 1:3 with steps lw 2 lc rgb '#d62728' title 'smc_identified'
unset logscale x
set xlabel 'tv_voltage [V]'
set xrange [*:*]
stats 'dist_tv_voltage.csv' skip 1 using 1 nooutput
b_ = 500; lo_ = STATS_min; hi_ = STATS_max
near_ = 0 ? (b_ > lo_ / 3 && b_ < hi_ * 3) : (b_ > lo_ - 0.5 * (hi_ - lo_) && b_ < hi_ + 0.5 * (hi_ - lo_))
if (near_) {
  lo_ = b_ < lo_ ? b_ : lo_; hi_ = b_ > hi_ ? b_ : hi_
  set xrange [0 ? lo_ / 1.1 : lo_ - 0.05 * (hi_ - lo_) : 0 ? hi_ * 1.1 : hi_ + 0.05 * (hi_ - lo_)]
  set arrow 1 from first b_, graph 0 to first b_, graph 1 nohead dt 3 lw 2 lc rgb '#000000'
  unset label 1
} else {
  unset arrow 1
  set label 1 sprintf('spec bound %g V, off the scale', b_) at graph 0.98, graph 0.92 right
}
plot 'dist_tv_voltage.csv' skip 1 using 1:2 with steps lw 2 lc rgb '#1f77b4' title 'pi_identified', 'dist_tv_voltage.csv' skip 1 using 1:3 with steps lw 2 lc rgb '#d62728' title 'smc_identified'
unset multiplot
unset logscale x
unset arrow 1
unset label 1
set xrange [*:*]
unset ylabel
set xlabel 't [s]'

set terminal svg size 1200,760 dynamic enhanced font 'Sans,11' background rgb 'white'
set datafile separator ','
set grid
set key below
set termoption noenhanced
set output 'envelope.svg'
set key below
set multiplot layout 2,2 title '5-95 % envelope (band) and median (line) over the Monte Carlo draws'
set title 'pi_identified'
set ylabel 'link angle q [rad]'
set yrange [-0.10259178221225738:2.154427426457405]
plot 'envelope.csv' skip 1 using 1:2:4 with filledcurves fs transparent solid 0.3 lc rgb '#1f77b4' title '5-95 %', '' skip 1 using 1:3 with lines lw 2 lc rgb '#1f77b4' title 'median'
set title 'smc_identified'
set ylabel 'link angle q [rad]'
set yrange [-0.10259178221225738:2.154427426457405]
plot 'envelope.csv' skip 1 using 1:8:10 with filledcurves fs transparent solid 0.3 lc rgb '#d62728' title '5-95 %', '' skip 1 using 1:9 with lines lw 2 lc rgb '#d62728' title 'median'
set title 'pi_identified'
set ylabel 'motor error (theta_ref - theta)/N [rad]'
set yrange [-0.5831902827322484:0.42363742545247074]
plot 'envelope.csv' skip 1 using 1:5:7 with filledcurves fs transparent solid 0.3 lc rgb '#1f77b4' title '5-95 %', '' skip 1 using 1:6 with lines lw 2 lc rgb '#1f77b4' title 'median'
set title 'smc_identified'
set ylabel 'motor error (theta_ref - theta)/N [rad]'
set yrange [-0.5831902827322484:0.42363742545247074]
plot 'envelope.csv' skip 1 using 1:11:13 with filledcurves fs transparent solid 0.3 lc rgb '#d62728' title '5-95 %', '' skip 1 using 1:12 with lines lw 2 lc rgb '#d62728' title 'median'
unset multiplot
set yrange [*:*]
unset title

set terminal svg size 1200,760 dynamic enhanced font 'Sans,11' background rgb 'white'
set datafile separator ','
set grid
set key below
set termoption noenhanced
set output 'worst_case.svg'
set key below
set multiplot layout 2,2 title 'Worst-case plant (largest cost) against the nominal plant'
set title 'pi_identified'
set ylabel 'q [rad]'
plot 'worst/pi_identified.csv' skip 1 using 1:2 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/pi_identified_nominal.csv' skip 1 using 1:2 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal', 'worst/pi_identified_nominal.csv' skip 1 using 1:($4-0.08) with lines dt 3 lw 1.5 lc rgb '#000000' title 'q_ref ± 0.08 rad (spec)', '' skip 1 using 1:($4+0.08) with lines dt 3 lw 1.5 lc rgb '#000000' notitle
set title 'smc_identified'
set ylabel 'q [rad]'
plot 'worst/smc_identified.csv' skip 1 using 1:2 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/smc_identified_nominal.csv' skip 1 using 1:2 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal', 'worst/smc_identified_nominal.csv' skip 1 using 1:($4-0.08) with lines dt 3 lw 1.5 lc rgb '#000000' title 'q_ref ± 0.08 rad (spec)', '' skip 1 using 1:($4+0.08) with lines dt 3 lw 1.5 lc rgb '#000000' notitle
set title 'pi_identified'
set ylabel 'motor error, link side [rad]'
plot 'worst/pi_identified.csv' skip 1 using 1:3 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/pi_identified_nominal.csv' skip 1 using 1:3 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal'
set title 'smc_identified'
set ylabel 'motor error, link side [rad]'
plot 'worst/smc_identified.csv' skip 1 using 1:3 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/smc_identified_nominal.csv' skip 1 using 1:3 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal'
unset multiplot

set terminal svg size 1200,600 dynamic enhanced font 'Sans,11' background rgb 'white'
set datafile separator ','
set grid
set key below
set termoption noenhanced
set output 'sweeps.svg'
set key below
set multiplot layout 2,4 title 'Cost against one parameter error at a time (log scale)'
set logscale y
set format y '%.0e'
set xlabel 'relative error [1]'
set ylabel 'cost [1]'
set title 'R'
set xtics (-0.2, -0.1, 0, 0.1, 0.2)
plot 'sweeps.csv' skip 1 using ($1==0 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_identified', 'sweeps.csv' skip 1 using ($1==0 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_identified'
set title 'L'
set xtics (-0.2, -0.1, 0, 0.1, 0.2)
plot 'sweeps.csv' skip 1 using ($1==1 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_identified', 'sweeps.csv' skip 1 using ($1==1 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_identified'
set title 'Jm'
set xtics (-0.3, -0.15, 0, 0.15, 0.3)
plot 'sweeps.csv' skip 1 using ($1==2 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_identified', 'sweeps.csv' skip 1 using ($1==2 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_identified'
set title 'm1'
set xtics (-0.5, -0.25, 0, 0.25, 0.5)
plot 'sweeps.csv' skip 1 using ($1==3 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_identified', 'sweeps.csv' skip 1 using ($1==3 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_identified'
set title 'J1'
set xtics (-0.3, -0.15, 0, 0.15, 0.3)
plot 'sweeps.csv' skip 1 using ($1==4 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_identified', 'sweeps.csv' skip 1 using ($1==4 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_identified'
set title 'f'
set xtics (-0.5, -0.25, 0, 0.25, 0.5)
plot 'sweeps.csv' skip 1 using ($1==5 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_identified', 'sweeps.csv' skip 1 using ($1==5 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_identified'
set title 'KE'
set xtics (-0.1, -0.05, 0, 0.05, 0.1)
plot 'sweeps.csv' skip 1 using ($1==6 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_identified', 'sweeps.csv' skip 1 using ($1==6 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_identified'
set title 'K'
set xtics (-0.3, -0.15, 0, 0.15, 0.3)
plot 'sweeps.csv' skip 1 using ($1==7 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_identified', 'sweeps.csv' skip 1 using ($1==7 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_identified'
unset multiplot
unset logscale y
set format y '%g'
set xtics autofreq
