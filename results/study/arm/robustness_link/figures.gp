# Regenerate the figures with: gnuplot figures.gp (in this folder)
set terminal svg size 1200,664 dynamic enhanced font 'Sans,11' background rgb 'white'
set datafile separator ','
set grid
set key below
set key off
set termoption noenhanced

set output 'tornado_cost.svg'
set multiplot layout 1,5 title 'Cost on the perturbed plant / cost on the nominal plant, at each end of the box (blue: low end, red: high end)'
set ytics ('R_1' 0, 'R_2' 1, 'L_1' 2, 'L_2' 3, 'Jm_1' 4, 'Jm_2' 5, 'm1_1' 6, 'm1_2' 7, 'J1_1' 8, 'J1_2' 9, 'f_1' 10, 'f_2' 11, 'KE_1' 12, 'KE_2' 13, 'K_1' 14, 'K_2' 15)
set yrange [-0.7:15.7]
set logscale x
set xrange [0.5786704909858121:115.81083294465226]
set xlabel 'cost / nominal cost [1]'
set title 'pi_tuned'
plot 'tornado_cost.csv' skip 1 using (($3+$5)/2):($1+0.18):(($3<$5)?$3:$5):(($3<$5)?$5:$3):($1):($1+0.36) with boxxyerror fs solid 0.7 lc rgb '#1f77b4', '' skip 1 using (($4+$5)/2):($1-0.18):(($4<$5)?$4:$5):(($4<$5)?$5:$4):($1-0.36):($1) with boxxyerror fs solid 0.7 lc rgb '#d62728', '' skip 1 using (1):1 with lines dt 2 lc rgb '#444444'
set title 'smc_tuned'
plot 'tornado_cost.csv' skip 1 using (($6+$8)/2):($1+0.18):(($6<$8)?$6:$8):(($6<$8)?$8:$6):($1):($1+0.36) with boxxyerror fs solid 0.7 lc rgb '#1f77b4', '' skip 1 using (($7+$8)/2):($1-0.18):(($7<$8)?$7:$8):(($7<$8)?$8:$7):($1-0.36):($1) with boxxyerror fs solid 0.7 lc rgb '#d62728', '' skip 1 using (1):1 with lines dt 2 lc rgb '#444444'
set title 'sfb_tuned'
plot 'tornado_cost.csv' skip 1 using (($9+$11)/2):($1+0.18):(($9<$11)?$9:$11):(($9<$11)?$11:$9):($1):($1+0.36) with boxxyerror fs solid 0.7 lc rgb '#1f77b4', '' skip 1 using (($10+$11)/2):($1-0.18):(($10<$11)?$10:$11):(($10<$11)?$11:$10):($1-0.36):($1) with boxxyerror fs solid 0.7 lc rgb '#d62728', '' skip 1 using (1):1 with lines dt 2 lc rgb '#444444'
set title 'pdg_tuned'
plot 'tornado_cost.csv' skip 1 using (($12+$14)/2):($1+0.18):(($12<$14)?$12:$14):(($12<$14)?$14:$12):($1):($1+0.36) with boxxyerror fs solid 0.7 lc rgb '#1f77b4', '' skip 1 using (($13+$14)/2):($1-0.18):(($13<$14)?$13:$14):(($13<$14)?$14:$13):($1-0.36):($1) with boxxyerror fs solid 0.7 lc rgb '#d62728', '' skip 1 using (1):1 with lines dt 2 lc rgb '#444444'
set title 'composite_tuned'
plot 'tornado_cost.csv' skip 1 using (($15+$17)/2):($1+0.18):(($15<$17)?$15:$17):(($15<$17)?$17:$15):($1):($1+0.36) with boxxyerror fs solid 0.7 lc rgb '#1f77b4', '' skip 1 using (($16+$17)/2):($1-0.18):(($16<$17)?$16:$17):(($16<$17)?$17:$16):($1-0.36):($1) with boxxyerror fs solid 0.7 lc rgb '#d62728', '' skip 1 using (1):1 with lines dt 2 lc rgb '#444444'
unset multiplot
unset logscale x
set yrange [*:*]
set xrange [*:*]
set ytics autofreq
unset arrow 1
unset xlabel

set output 'tornado_margin.svg'
set multiplot layout 1,5 title 'Spec margin (>= 0: acceptable) at each end of the parameter box, the others nominal (blue: low end, red: high end)'
set ytics ('R_1' 0, 'R_2' 1, 'L_1' 2, 'L_2' 3, 'Jm_1' 4, 'Jm_2' 5, 'm1_1' 6, 'm1_2' 7, 'J1_1' 8, 'J1_2' 9, 'f_1' 10, 'f_2' 11, 'KE_1' 12, 'KE_2' 13, 'K_1' 14, 'K_2' 15)
set yrange [-0.7:15.7]
unset logscale x
set xrange [-2.05:0.32314820864048815]
set xlabel 'spec margin [1]'
set arrow 1 from first 0, graph 0 to first 0, graph 1 nohead dt 3 lw 2 lc rgb '#000000'
set title 'pi_tuned'
plot 'tornado_margin.csv' skip 1 using (($3+$5)/2):($1+0.18):(($3<$5)?$3:$5):(($3<$5)?$5:$3):($1):($1+0.36) with boxxyerror fs solid 0.7 lc rgb '#1f77b4', '' skip 1 using (($4+$5)/2):($1-0.18):(($4<$5)?$4:$5):(($4<$5)?$5:$4):($1-0.36):($1) with boxxyerror fs solid 0.7 lc rgb '#d62728', '' skip 1 using (0):1 with lines dt 2 lc rgb '#444444'
set title 'smc_tuned'
plot 'tornado_margin.csv' skip 1 using (($6+$8)/2):($1+0.18):(($6<$8)?$6:$8):(($6<$8)?$8:$6):($1):($1+0.36) with boxxyerror fs solid 0.7 lc rgb '#1f77b4', '' skip 1 using (($7+$8)/2):($1-0.18):(($7<$8)?$7:$8):(($7<$8)?$8:$7):($1-0.36):($1) with boxxyerror fs solid 0.7 lc rgb '#d62728', '' skip 1 using (0):1 with lines dt 2 lc rgb '#444444'
set title 'sfb_tuned'
plot 'tornado_margin.csv' skip 1 using (($9+$11)/2):($1+0.18):(($9<$11)?$9:$11):(($9<$11)?$11:$9):($1):($1+0.36) with boxxyerror fs solid 0.7 lc rgb '#1f77b4', '' skip 1 using (($10+$11)/2):($1-0.18):(($10<$11)?$10:$11):(($10<$11)?$11:$10):($1-0.36):($1) with boxxyerror fs solid 0.7 lc rgb '#d62728', '' skip 1 using (0):1 with lines dt 2 lc rgb '#444444'
set title 'pdg_tuned'
plot 'tornado_margin.csv' skip 1 using (($12+$14)/2):($1+0.18):(($12<$14)?$12:$14):(($12<$14)?$14:$12):($1):($1+0.36) with boxxyerror fs solid 0.7 lc rgb '#1f77b4', '' skip 1 using (($13+$14)/2):($1-0.18):(($13<$14)?$13:$14):(($13<$14)?$14:$13):($1-0.36):($1) with boxxyerror fs solid 0.7 lc rgb '#d62728', '' skip 1 using (0):1 with lines dt 2 lc rgb '#444444'
set title 'composite_tuned'
plot 'tornado_margin.csv' skip 1 using (($15+$17)/2):($1+0.18):(($15<$17)?$15:$17):(($15<$17)?$17:$15):($1):($1+0.36) with boxxyerror fs solid 0.7 lc rgb '#1f77b4', '' skip 1 using (($16+$17)/2):($1-0.18):(($16<$17)?$16:$17):(($16<$17)?$17:$16):($1-0.36):($1) with boxxyerror fs solid 0.7 lc rgb '#d62728', '' skip 1 using (0):1 with lines dt 2 lc rgb '#444444'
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
unset arrow 1
unset label 1
set xrange [*:*]
plot 'dist_itae_theta.csv' skip 1 using 1:2 with steps lw 2 lc rgb '#1f77b4' title 'pi_tuned', 'dist_itae_theta.csv' skip 1 using 1:3 with steps lw 2 lc rgb '#d62728' title 'smc_tuned', 'dist_itae_theta.csv' skip 1 using 1:4 with steps lw 2 lc rgb '#2ca02c' title 'sfb_tuned', 'dist_itae_theta.csv' skip 1 using 1:5 with steps lw 2 lc rgb '#9467bd' title 'pdg_tuned', 'dist_itae_theta.csv' skip 1 using 1:6 with steps lw 2 lc rgb '#ff7f0e' title 'composite_tuned'
set logscale x
set xlabel 'max_abs_e_q [rad]'
set xrange [*:*]
stats 'dist_max_abs_e_q.csv' skip 1 using 1 nooutput
b_ = 0.2; lo_ = STATS_min; hi_ = STATS_max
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
plot 'dist_max_abs_e_q.csv' skip 1 using 1:2 with steps lw 2 lc rgb '#1f77b4' title 'pi_tuned', 'dist_max_abs_e_q.csv' skip 1 using 1:3 with steps lw 2 lc rgb '#d62728' title 'smc_tuned', 'dist_max_abs_e_q.csv' skip 1 using 1:4 with steps lw 2 lc rgb '#2ca02c' title 'sfb_tuned', 'dist_max_abs_e_q.csv' skip 1 using 1:5 with steps lw 2 lc rgb '#9467bd' title 'pdg_tuned', 'dist_max_abs_e_q.csv' skip 1 using 1:6 with steps lw 2 lc rgb '#ff7f0e' title 'composite_tuned'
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
plot 'dist_peak_current.csv' skip 1 using 1:2 with steps lw 2 lc rgb '#1f77b4' title 'pi_tuned', 'dist_peak_current.csv' skip 1 using 1:3 with steps lw 2 lc rgb '#d62728' title 'smc_tuned', 'dist_peak_current.csv' skip 1 using 1:4 with steps lw 2 lc rgb '#2ca02c' title 'sfb_tuned', 'dist_peak_current.csv' skip 1 using 1:5 with steps lw 2 lc rgb '#9467bd' title 'pdg_tuned', 'dist_peak_current.csv' skip 1 using 1:6 with steps lw 2 lc rgb '#ff7f0e' title 'composite_tuned'
set logscale x
set xlabel 'tv_voltage [V]'
set xrange [*:*]
stats 'dist_tv_voltage.csv' skip 1 using 1 nooutput
b_ = 1000; lo_ = STATS_min; hi_ = STATS_max
near_ = 1 ? (b_ > lo_ / 3 && b_ < hi_ * 3) : (b_ > lo_ - 0.5 * (hi_ - lo_) && b_ < hi_ + 0.5 * (hi_ - lo_))
if (near_) {
  lo_ = b_ < lo_ ? b_ : lo_; hi_ = b_ > hi_ ? b_ : hi_
  set xrange [1 ? lo_ / 1.1 : lo_ - 0.05 * (hi_ - lo_) : 1 ? hi_ * 1.1 : hi_ + 0.05 * (hi_ - lo_)]
  set arrow 1 from first b_, graph 0 to first b_, graph 1 nohead dt 3 lw 2 lc rgb '#000000'
  unset label 1
} else {
  unset arrow 1
  set label 1 sprintf('spec bound %g V, off the scale', b_) at graph 0.98, graph 0.92 right
}
plot 'dist_tv_voltage.csv' skip 1 using 1:2 with steps lw 2 lc rgb '#1f77b4' title 'pi_tuned', 'dist_tv_voltage.csv' skip 1 using 1:3 with steps lw 2 lc rgb '#d62728' title 'smc_tuned', 'dist_tv_voltage.csv' skip 1 using 1:4 with steps lw 2 lc rgb '#2ca02c' title 'sfb_tuned', 'dist_tv_voltage.csv' skip 1 using 1:5 with steps lw 2 lc rgb '#9467bd' title 'pdg_tuned', 'dist_tv_voltage.csv' skip 1 using 1:6 with steps lw 2 lc rgb '#ff7f0e' title 'composite_tuned'
unset multiplot
unset logscale x
unset arrow 1
unset label 1
set xrange [*:*]
unset ylabel
set xlabel 't [s]'

set terminal svg size 1200,1520 dynamic enhanced font 'Sans,11' background rgb 'white'
set datafile separator ','
set grid
set key below
set termoption noenhanced
set output 'envelope.svg'
set key below
set multiplot layout 4,5 title '5-95 % envelope (band) and median (line) over the Monte Carlo draws'
set title 'pi_tuned, joint 1'
set ylabel 'link angle q [rad]'
set yrange [-0.08535269777828945:1.777080750598252]
plot 'envelope.csv' skip 1 using 1:2:4 with filledcurves fs transparent solid 0.3 lc rgb '#1f77b4' title '5-95 %', '' skip 1 using 1:3 with lines lw 2 lc rgb '#1f77b4' title 'median'
set title 'smc_tuned, joint 1'
set ylabel 'link angle q [rad]'
set yrange [-0.08535269777828945:1.777080750598252]
plot 'envelope.csv' skip 1 using 1:14:16 with filledcurves fs transparent solid 0.3 lc rgb '#d62728' title '5-95 %', '' skip 1 using 1:15 with lines lw 2 lc rgb '#d62728' title 'median'
set title 'sfb_tuned, joint 1'
set ylabel 'link angle q [rad]'
set yrange [-0.08535269777828945:1.777080750598252]
plot 'envelope.csv' skip 1 using 1:26:28 with filledcurves fs transparent solid 0.3 lc rgb '#2ca02c' title '5-95 %', '' skip 1 using 1:27 with lines lw 2 lc rgb '#2ca02c' title 'median'
set title 'pdg_tuned, joint 1'
set ylabel 'link angle q [rad]'
set yrange [-0.08535269777828945:1.777080750598252]
plot 'envelope.csv' skip 1 using 1:38:40 with filledcurves fs transparent solid 0.3 lc rgb '#9467bd' title '5-95 %', '' skip 1 using 1:39 with lines lw 2 lc rgb '#9467bd' title 'median'
set title 'composite_tuned, joint 1'
set ylabel 'link angle q [rad]'
set yrange [-0.08535269777828945:1.777080750598252]
plot 'envelope.csv' skip 1 using 1:50:52 with filledcurves fs transparent solid 0.3 lc rgb '#ff7f0e' title '5-95 %', '' skip 1 using 1:51 with lines lw 2 lc rgb '#ff7f0e' title 'median'
set title 'pi_tuned, joint 1'
set ylabel 'motor error (theta_ref - theta)/N [rad]'
set yrange [-0.3478807819634676:0.9418024180084464]
plot 'envelope.csv' skip 1 using 1:5:7 with filledcurves fs transparent solid 0.3 lc rgb '#1f77b4' title '5-95 %', '' skip 1 using 1:6 with lines lw 2 lc rgb '#1f77b4' title 'median'
set title 'smc_tuned, joint 1'
set ylabel 'motor error (theta_ref - theta)/N [rad]'
set yrange [-0.3478807819634676:0.9418024180084464]
plot 'envelope.csv' skip 1 using 1:17:19 with filledcurves fs transparent solid 0.3 lc rgb '#d62728' title '5-95 %', '' skip 1 using 1:18 with lines lw 2 lc rgb '#d62728' title 'median'
set title 'sfb_tuned, joint 1'
set ylabel 'motor error (theta_ref - theta)/N [rad]'
set yrange [-0.3478807819634676:0.9418024180084464]
plot 'envelope.csv' skip 1 using 1:29:31 with filledcurves fs transparent solid 0.3 lc rgb '#2ca02c' title '5-95 %', '' skip 1 using 1:30 with lines lw 2 lc rgb '#2ca02c' title 'median'
set title 'pdg_tuned, joint 1'
set ylabel 'motor error (theta_ref - theta)/N [rad]'
set yrange [-0.3478807819634676:0.9418024180084464]
plot 'envelope.csv' skip 1 using 1:41:43 with filledcurves fs transparent solid 0.3 lc rgb '#9467bd' title '5-95 %', '' skip 1 using 1:42 with lines lw 2 lc rgb '#9467bd' title 'median'
set title 'composite_tuned, joint 1'
set ylabel 'motor error (theta_ref - theta)/N [rad]'
set yrange [-0.3478807819634676:0.9418024180084464]
plot 'envelope.csv' skip 1 using 1:53:55 with filledcurves fs transparent solid 0.3 lc rgb '#ff7f0e' title '5-95 %', '' skip 1 using 1:54 with lines lw 2 lc rgb '#ff7f0e' title 'median'
set title 'pi_tuned, joint 2'
set ylabel 'link angle q [rad]'
set yrange [-0.06213281427975744:0.9837329564942047]
plot 'envelope.csv' skip 1 using 1:8:10 with filledcurves fs transparent solid 0.3 lc rgb '#1f77b4' title '5-95 %', '' skip 1 using 1:9 with lines lw 2 lc rgb '#1f77b4' title 'median'
set title 'smc_tuned, joint 2'
set ylabel 'link angle q [rad]'
set yrange [-0.06213281427975744:0.9837329564942047]
plot 'envelope.csv' skip 1 using 1:20:22 with filledcurves fs transparent solid 0.3 lc rgb '#d62728' title '5-95 %', '' skip 1 using 1:21 with lines lw 2 lc rgb '#d62728' title 'median'
set title 'sfb_tuned, joint 2'
set ylabel 'link angle q [rad]'
set yrange [-0.06213281427975744:0.9837329564942047]
plot 'envelope.csv' skip 1 using 1:32:34 with filledcurves fs transparent solid 0.3 lc rgb '#2ca02c' title '5-95 %', '' skip 1 using 1:33 with lines lw 2 lc rgb '#2ca02c' title 'median'
set title 'pdg_tuned, joint 2'
set ylabel 'link angle q [rad]'
set yrange [-0.06213281427975744:0.9837329564942047]
plot 'envelope.csv' skip 1 using 1:44:46 with filledcurves fs transparent solid 0.3 lc rgb '#9467bd' title '5-95 %', '' skip 1 using 1:45 with lines lw 2 lc rgb '#9467bd' title 'median'
set title 'composite_tuned, joint 2'
set ylabel 'link angle q [rad]'
set yrange [-0.06213281427975744:0.9837329564942047]
plot 'envelope.csv' skip 1 using 1:56:58 with filledcurves fs transparent solid 0.3 lc rgb '#ff7f0e' title '5-95 %', '' skip 1 using 1:57 with lines lw 2 lc rgb '#ff7f0e' title 'median'
set title 'pi_tuned, joint 2'
set ylabel 'motor error (theta_ref - theta)/N [rad]'
set yrange [-0.16728006295859812:0.18850834511220446]
plot 'envelope.csv' skip 1 using 1:11:13 with filledcurves fs transparent solid 0.3 lc rgb '#1f77b4' title '5-95 %', '' skip 1 using 1:12 with lines lw 2 lc rgb '#1f77b4' title 'median'
set title 'smc_tuned, joint 2'
set ylabel 'motor error (theta_ref - theta)/N [rad]'
set yrange [-0.16728006295859812:0.18850834511220446]
plot 'envelope.csv' skip 1 using 1:23:25 with filledcurves fs transparent solid 0.3 lc rgb '#d62728' title '5-95 %', '' skip 1 using 1:24 with lines lw 2 lc rgb '#d62728' title 'median'
set title 'sfb_tuned, joint 2'
set ylabel 'motor error (theta_ref - theta)/N [rad]'
set yrange [-0.16728006295859812:0.18850834511220446]
plot 'envelope.csv' skip 1 using 1:35:37 with filledcurves fs transparent solid 0.3 lc rgb '#2ca02c' title '5-95 %', '' skip 1 using 1:36 with lines lw 2 lc rgb '#2ca02c' title 'median'
set title 'pdg_tuned, joint 2'
set ylabel 'motor error (theta_ref - theta)/N [rad]'
set yrange [-0.16728006295859812:0.18850834511220446]
plot 'envelope.csv' skip 1 using 1:47:49 with filledcurves fs transparent solid 0.3 lc rgb '#9467bd' title '5-95 %', '' skip 1 using 1:48 with lines lw 2 lc rgb '#9467bd' title 'median'
set title 'composite_tuned, joint 2'
set ylabel 'motor error (theta_ref - theta)/N [rad]'
set yrange [-0.16728006295859812:0.18850834511220446]
plot 'envelope.csv' skip 1 using 1:59:61 with filledcurves fs transparent solid 0.3 lc rgb '#ff7f0e' title '5-95 %', '' skip 1 using 1:60 with lines lw 2 lc rgb '#ff7f0e' title 'median'
unset multiplot
set yrange [*:*]
unset title

set terminal svg size 1200,1520 dynamic enhanced font 'Sans,11' background rgb 'white'
set datafile separator ','
set grid
set key below
set termoption noenhanced
set output 'worst_case.svg'
set key below
set multiplot layout 4,5 title 'Worst-case plant (largest cost) against the nominal plant'
set title 'pi_tuned, joint 1'
set ylabel 'q [rad]'
plot 'worst/pi_tuned.csv' skip 1 using 1:2 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/pi_tuned_nominal.csv' skip 1 using 1:2 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal', 'worst/pi_tuned_nominal.csv' skip 1 using 1:($4-0.2) with lines dt 3 lw 1.5 lc rgb '#000000' title 'q_ref ± 0.2 rad (spec)', '' skip 1 using 1:($4+0.2) with lines dt 3 lw 1.5 lc rgb '#000000' notitle
set title 'smc_tuned, joint 1'
set ylabel 'q [rad]'
plot 'worst/smc_tuned.csv' skip 1 using 1:2 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/smc_tuned_nominal.csv' skip 1 using 1:2 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal', 'worst/smc_tuned_nominal.csv' skip 1 using 1:($4-0.2) with lines dt 3 lw 1.5 lc rgb '#000000' title 'q_ref ± 0.2 rad (spec)', '' skip 1 using 1:($4+0.2) with lines dt 3 lw 1.5 lc rgb '#000000' notitle
set title 'sfb_tuned, joint 1'
set ylabel 'q [rad]'
plot 'worst/sfb_tuned.csv' skip 1 using 1:2 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/sfb_tuned_nominal.csv' skip 1 using 1:2 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal', 'worst/sfb_tuned_nominal.csv' skip 1 using 1:($4-0.2) with lines dt 3 lw 1.5 lc rgb '#000000' title 'q_ref ± 0.2 rad (spec)', '' skip 1 using 1:($4+0.2) with lines dt 3 lw 1.5 lc rgb '#000000' notitle
set title 'pdg_tuned, joint 1'
set ylabel 'q [rad]'
plot 'worst/pdg_tuned.csv' skip 1 using 1:2 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/pdg_tuned_nominal.csv' skip 1 using 1:2 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal', 'worst/pdg_tuned_nominal.csv' skip 1 using 1:($4-0.2) with lines dt 3 lw 1.5 lc rgb '#000000' title 'q_ref ± 0.2 rad (spec)', '' skip 1 using 1:($4+0.2) with lines dt 3 lw 1.5 lc rgb '#000000' notitle
set title 'composite_tuned, joint 1'
set ylabel 'q [rad]'
plot 'worst/composite_tuned.csv' skip 1 using 1:2 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/composite_tuned_nominal.csv' skip 1 using 1:2 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal', 'worst/composite_tuned_nominal.csv' skip 1 using 1:($4-0.2) with lines dt 3 lw 1.5 lc rgb '#000000' title 'q_ref ± 0.2 rad (spec)', '' skip 1 using 1:($4+0.2) with lines dt 3 lw 1.5 lc rgb '#000000' notitle
set title 'pi_tuned, joint 1'
set ylabel 'motor error, link side [rad]'
plot 'worst/pi_tuned.csv' skip 1 using 1:3 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/pi_tuned_nominal.csv' skip 1 using 1:3 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal'
set title 'smc_tuned, joint 1'
set ylabel 'motor error, link side [rad]'
plot 'worst/smc_tuned.csv' skip 1 using 1:3 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/smc_tuned_nominal.csv' skip 1 using 1:3 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal'
set title 'sfb_tuned, joint 1'
set ylabel 'motor error, link side [rad]'
plot 'worst/sfb_tuned.csv' skip 1 using 1:3 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/sfb_tuned_nominal.csv' skip 1 using 1:3 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal'
set title 'pdg_tuned, joint 1'
set ylabel 'motor error, link side [rad]'
plot 'worst/pdg_tuned.csv' skip 1 using 1:3 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/pdg_tuned_nominal.csv' skip 1 using 1:3 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal'
set title 'composite_tuned, joint 1'
set ylabel 'motor error, link side [rad]'
plot 'worst/composite_tuned.csv' skip 1 using 1:3 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/composite_tuned_nominal.csv' skip 1 using 1:3 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal'
set title 'pi_tuned, joint 2'
set ylabel 'q [rad]'
plot 'worst/pi_tuned.csv' skip 1 using 1:5 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/pi_tuned_nominal.csv' skip 1 using 1:5 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal', 'worst/pi_tuned_nominal.csv' skip 1 using 1:($7-0.2) with lines dt 3 lw 1.5 lc rgb '#000000' title 'q_ref ± 0.2 rad (spec)', '' skip 1 using 1:($7+0.2) with lines dt 3 lw 1.5 lc rgb '#000000' notitle
set title 'smc_tuned, joint 2'
set ylabel 'q [rad]'
plot 'worst/smc_tuned.csv' skip 1 using 1:5 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/smc_tuned_nominal.csv' skip 1 using 1:5 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal', 'worst/smc_tuned_nominal.csv' skip 1 using 1:($7-0.2) with lines dt 3 lw 1.5 lc rgb '#000000' title 'q_ref ± 0.2 rad (spec)', '' skip 1 using 1:($7+0.2) with lines dt 3 lw 1.5 lc rgb '#000000' notitle
set title 'sfb_tuned, joint 2'
set ylabel 'q [rad]'
plot 'worst/sfb_tuned.csv' skip 1 using 1:5 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/sfb_tuned_nominal.csv' skip 1 using 1:5 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal', 'worst/sfb_tuned_nominal.csv' skip 1 using 1:($7-0.2) with lines dt 3 lw 1.5 lc rgb '#000000' title 'q_ref ± 0.2 rad (spec)', '' skip 1 using 1:($7+0.2) with lines dt 3 lw 1.5 lc rgb '#000000' notitle
set title 'pdg_tuned, joint 2'
set ylabel 'q [rad]'
plot 'worst/pdg_tuned.csv' skip 1 using 1:5 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/pdg_tuned_nominal.csv' skip 1 using 1:5 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal', 'worst/pdg_tuned_nominal.csv' skip 1 using 1:($7-0.2) with lines dt 3 lw 1.5 lc rgb '#000000' title 'q_ref ± 0.2 rad (spec)', '' skip 1 using 1:($7+0.2) with lines dt 3 lw 1.5 lc rgb '#000000' notitle
set title 'composite_tuned, joint 2'
set ylabel 'q [rad]'
plot 'worst/composite_tuned.csv' skip 1 using 1:5 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/composite_tuned_nominal.csv' skip 1 using 1:5 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal', 'worst/composite_tuned_nominal.csv' skip 1 using 1:($7-0.2) with lines dt 3 lw 1.5 lc rgb '#000000' title 'q_ref ± 0.2 rad (spec)', '' skip 1 using 1:($7+0.2) with lines dt 3 lw 1.5 lc rgb '#000000' notitle
set title 'pi_tuned, joint 2'
set ylabel 'motor error, link side [rad]'
plot 'worst/pi_tuned.csv' skip 1 using 1:6 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/pi_tuned_nominal.csv' skip 1 using 1:6 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal'
set title 'smc_tuned, joint 2'
set ylabel 'motor error, link side [rad]'
plot 'worst/smc_tuned.csv' skip 1 using 1:6 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/smc_tuned_nominal.csv' skip 1 using 1:6 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal'
set title 'sfb_tuned, joint 2'
set ylabel 'motor error, link side [rad]'
plot 'worst/sfb_tuned.csv' skip 1 using 1:6 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/sfb_tuned_nominal.csv' skip 1 using 1:6 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal'
set title 'pdg_tuned, joint 2'
set ylabel 'motor error, link side [rad]'
plot 'worst/pdg_tuned.csv' skip 1 using 1:6 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/pdg_tuned_nominal.csv' skip 1 using 1:6 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal'
set title 'composite_tuned, joint 2'
set ylabel 'motor error, link side [rad]'
plot 'worst/composite_tuned.csv' skip 1 using 1:6 with lines lw 2 lc rgb '#d62728' title 'worst case', 'worst/composite_tuned_nominal.csv' skip 1 using 1:6 with lines lw 1.5 lc rgb '#1f77b4' title 'nominal'
unset multiplot

set terminal svg size 1200,1200 dynamic enhanced font 'Sans,11' background rgb 'white'
set datafile separator ','
set grid
set key below
set termoption noenhanced
set output 'sweeps.svg'
set key below
set multiplot layout 4,4 title 'Cost against one parameter error at a time (log scale)'
set logscale y
set format y '%.0e'
set xlabel 'relative error [1]'
set ylabel 'cost [1]'
set title 'R_1'
set xtics (-0.2, -0.1, 0, 0.1, 0.2)
plot 'sweeps.csv' skip 1 using ($1==0 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_tuned', 'sweeps.csv' skip 1 using ($1==0 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_tuned', 'sweeps.csv' skip 1 using ($1==0 ? $2 : NaN):7 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#2ca02c' title 'sfb_tuned', 'sweeps.csv' skip 1 using ($1==0 ? $2 : NaN):9 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#9467bd' title 'pdg_tuned', 'sweeps.csv' skip 1 using ($1==0 ? $2 : NaN):11 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#ff7f0e' title 'composite_tuned'
set title 'R_2'
set xtics (-0.2, -0.1, 0, 0.1, 0.2)
plot 'sweeps.csv' skip 1 using ($1==1 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_tuned', 'sweeps.csv' skip 1 using ($1==1 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_tuned', 'sweeps.csv' skip 1 using ($1==1 ? $2 : NaN):7 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#2ca02c' title 'sfb_tuned', 'sweeps.csv' skip 1 using ($1==1 ? $2 : NaN):9 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#9467bd' title 'pdg_tuned', 'sweeps.csv' skip 1 using ($1==1 ? $2 : NaN):11 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#ff7f0e' title 'composite_tuned'
set title 'L_1'
set xtics (-0.2, -0.1, 0, 0.1, 0.2)
plot 'sweeps.csv' skip 1 using ($1==2 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_tuned', 'sweeps.csv' skip 1 using ($1==2 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_tuned', 'sweeps.csv' skip 1 using ($1==2 ? $2 : NaN):7 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#2ca02c' title 'sfb_tuned', 'sweeps.csv' skip 1 using ($1==2 ? $2 : NaN):9 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#9467bd' title 'pdg_tuned', 'sweeps.csv' skip 1 using ($1==2 ? $2 : NaN):11 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#ff7f0e' title 'composite_tuned'
set title 'L_2'
set xtics (-0.2, -0.1, 0, 0.1, 0.2)
plot 'sweeps.csv' skip 1 using ($1==3 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_tuned', 'sweeps.csv' skip 1 using ($1==3 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_tuned', 'sweeps.csv' skip 1 using ($1==3 ? $2 : NaN):7 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#2ca02c' title 'sfb_tuned', 'sweeps.csv' skip 1 using ($1==3 ? $2 : NaN):9 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#9467bd' title 'pdg_tuned', 'sweeps.csv' skip 1 using ($1==3 ? $2 : NaN):11 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#ff7f0e' title 'composite_tuned'
set title 'Jm_1'
set xtics (-0.3, -0.15, 0, 0.15, 0.3)
plot 'sweeps.csv' skip 1 using ($1==4 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_tuned', 'sweeps.csv' skip 1 using ($1==4 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_tuned', 'sweeps.csv' skip 1 using ($1==4 ? $2 : NaN):7 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#2ca02c' title 'sfb_tuned', 'sweeps.csv' skip 1 using ($1==4 ? $2 : NaN):9 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#9467bd' title 'pdg_tuned', 'sweeps.csv' skip 1 using ($1==4 ? $2 : NaN):11 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#ff7f0e' title 'composite_tuned'
set title 'Jm_2'
set xtics (-0.3, -0.15, 0, 0.15, 0.3)
plot 'sweeps.csv' skip 1 using ($1==5 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_tuned', 'sweeps.csv' skip 1 using ($1==5 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_tuned', 'sweeps.csv' skip 1 using ($1==5 ? $2 : NaN):7 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#2ca02c' title 'sfb_tuned', 'sweeps.csv' skip 1 using ($1==5 ? $2 : NaN):9 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#9467bd' title 'pdg_tuned', 'sweeps.csv' skip 1 using ($1==5 ? $2 : NaN):11 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#ff7f0e' title 'composite_tuned'
set title 'm1_1'
set xtics (-0.5, -0.25, 0, 0.25, 0.5)
plot 'sweeps.csv' skip 1 using ($1==6 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_tuned', 'sweeps.csv' skip 1 using ($1==6 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_tuned', 'sweeps.csv' skip 1 using ($1==6 ? $2 : NaN):7 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#2ca02c' title 'sfb_tuned', 'sweeps.csv' skip 1 using ($1==6 ? $2 : NaN):9 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#9467bd' title 'pdg_tuned', 'sweeps.csv' skip 1 using ($1==6 ? $2 : NaN):11 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#ff7f0e' title 'composite_tuned'
set title 'm1_2'
set xtics (-0.5, -0.25, 0, 0.25, 0.5)
plot 'sweeps.csv' skip 1 using ($1==7 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_tuned', 'sweeps.csv' skip 1 using ($1==7 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_tuned', 'sweeps.csv' skip 1 using ($1==7 ? $2 : NaN):7 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#2ca02c' title 'sfb_tuned', 'sweeps.csv' skip 1 using ($1==7 ? $2 : NaN):9 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#9467bd' title 'pdg_tuned', 'sweeps.csv' skip 1 using ($1==7 ? $2 : NaN):11 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#ff7f0e' title 'composite_tuned'
set title 'J1_1'
set xtics (-0.3, -0.15, 0, 0.15, 0.3)
plot 'sweeps.csv' skip 1 using ($1==8 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_tuned', 'sweeps.csv' skip 1 using ($1==8 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_tuned', 'sweeps.csv' skip 1 using ($1==8 ? $2 : NaN):7 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#2ca02c' title 'sfb_tuned', 'sweeps.csv' skip 1 using ($1==8 ? $2 : NaN):9 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#9467bd' title 'pdg_tuned', 'sweeps.csv' skip 1 using ($1==8 ? $2 : NaN):11 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#ff7f0e' title 'composite_tuned'
set title 'J1_2'
set xtics (-0.3, -0.15, 0, 0.15, 0.3)
plot 'sweeps.csv' skip 1 using ($1==9 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_tuned', 'sweeps.csv' skip 1 using ($1==9 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_tuned', 'sweeps.csv' skip 1 using ($1==9 ? $2 : NaN):7 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#2ca02c' title 'sfb_tuned', 'sweeps.csv' skip 1 using ($1==9 ? $2 : NaN):9 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#9467bd' title 'pdg_tuned', 'sweeps.csv' skip 1 using ($1==9 ? $2 : NaN):11 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#ff7f0e' title 'composite_tuned'
set title 'f_1'
set xtics (-0.5, -0.25, 0, 0.25, 0.5)
plot 'sweeps.csv' skip 1 using ($1==10 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_tuned', 'sweeps.csv' skip 1 using ($1==10 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_tuned', 'sweeps.csv' skip 1 using ($1==10 ? $2 : NaN):7 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#2ca02c' title 'sfb_tuned', 'sweeps.csv' skip 1 using ($1==10 ? $2 : NaN):9 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#9467bd' title 'pdg_tuned', 'sweeps.csv' skip 1 using ($1==10 ? $2 : NaN):11 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#ff7f0e' title 'composite_tuned'
set title 'f_2'
set xtics (-0.5, -0.25, 0, 0.25, 0.5)
plot 'sweeps.csv' skip 1 using ($1==11 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_tuned', 'sweeps.csv' skip 1 using ($1==11 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_tuned', 'sweeps.csv' skip 1 using ($1==11 ? $2 : NaN):7 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#2ca02c' title 'sfb_tuned', 'sweeps.csv' skip 1 using ($1==11 ? $2 : NaN):9 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#9467bd' title 'pdg_tuned', 'sweeps.csv' skip 1 using ($1==11 ? $2 : NaN):11 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#ff7f0e' title 'composite_tuned'
set title 'KE_1'
set xtics (-0.1, -0.05, 0, 0.05, 0.1)
plot 'sweeps.csv' skip 1 using ($1==12 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_tuned', 'sweeps.csv' skip 1 using ($1==12 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_tuned', 'sweeps.csv' skip 1 using ($1==12 ? $2 : NaN):7 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#2ca02c' title 'sfb_tuned', 'sweeps.csv' skip 1 using ($1==12 ? $2 : NaN):9 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#9467bd' title 'pdg_tuned', 'sweeps.csv' skip 1 using ($1==12 ? $2 : NaN):11 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#ff7f0e' title 'composite_tuned'
set title 'KE_2'
set xtics (-0.1, -0.05, 0, 0.05, 0.1)
plot 'sweeps.csv' skip 1 using ($1==13 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_tuned', 'sweeps.csv' skip 1 using ($1==13 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_tuned', 'sweeps.csv' skip 1 using ($1==13 ? $2 : NaN):7 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#2ca02c' title 'sfb_tuned', 'sweeps.csv' skip 1 using ($1==13 ? $2 : NaN):9 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#9467bd' title 'pdg_tuned', 'sweeps.csv' skip 1 using ($1==13 ? $2 : NaN):11 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#ff7f0e' title 'composite_tuned'
set title 'K_1'
set xtics (-0.3, -0.15, 0, 0.15, 0.3)
plot 'sweeps.csv' skip 1 using ($1==14 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_tuned', 'sweeps.csv' skip 1 using ($1==14 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_tuned', 'sweeps.csv' skip 1 using ($1==14 ? $2 : NaN):7 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#2ca02c' title 'sfb_tuned', 'sweeps.csv' skip 1 using ($1==14 ? $2 : NaN):9 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#9467bd' title 'pdg_tuned', 'sweeps.csv' skip 1 using ($1==14 ? $2 : NaN):11 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#ff7f0e' title 'composite_tuned'
set title 'K_2'
set xtics (-0.3, -0.15, 0, 0.15, 0.3)
plot 'sweeps.csv' skip 1 using ($1==15 ? $2 : NaN):3 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#1f77b4' title 'pi_tuned', 'sweeps.csv' skip 1 using ($1==15 ? $2 : NaN):5 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#d62728' title 'smc_tuned', 'sweeps.csv' skip 1 using ($1==15 ? $2 : NaN):7 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#2ca02c' title 'sfb_tuned', 'sweeps.csv' skip 1 using ($1==15 ? $2 : NaN):9 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#9467bd' title 'pdg_tuned', 'sweeps.csv' skip 1 using ($1==15 ? $2 : NaN):11 with linespoints lw 1.5 pt 7 ps 0.4 lc rgb '#ff7f0e' title 'composite_tuned'
unset multiplot
unset logscale y
set format y '%g'
set xtics autofreq
