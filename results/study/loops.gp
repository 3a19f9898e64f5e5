# Regenerate with: gnuplot loops_analysis.gp (in this folder)
set terminal svg size 900,640 dynamic enhanced font 'Sans,11' background rgb 'white'
set datafile separator ','
set grid
set key below
set output 'loops_bode.svg'
set multiplot layout 2,1 title 'Loop L(z) broken at T* (docs/model.md section 10)'
set logscale x
set format x '10^{%L}'
set ylabel '|L| [dB]'
unset xlabel
plot 'loops/pi_bode.csv' skip 1 using 1:3 with lines lw 1.5 title 'PI', 'loops/smc_bode.csv' skip 1 using 1:3 with lines lw 1.5 title 'SMC', 'loops/pi_tuned_bode.csv' skip 1 using 1:3 with lines lw 1.5 title 'PI tuned', 'loops/smc_tuned_bode.csv' skip 1 using 1:3 with lines lw 1.5 title 'SMC tuned', 0 with lines dt 2 lc rgb 'gray' notitle
set xlabel 'f [Hz]'
set ylabel 'arg L [deg]'
set yrange [-180:180]
set ytics 45
plot 'loops/pi_bode.csv' skip 1 using 1:4 with lines lw 1.5 title 'PI', 'loops/smc_bode.csv' skip 1 using 1:4 with lines lw 1.5 title 'SMC', 'loops/pi_tuned_bode.csv' skip 1 using 1:4 with lines lw 1.5 title 'PI tuned', 'loops/smc_tuned_bode.csv' skip 1 using 1:4 with lines lw 1.5 title 'SMC tuned', -180 with lines dt 2 lc rgb 'gray' notitle, 180 with lines dt 2 lc rgb 'gray' notitle
unset multiplot
set autoscale y
set ytics autofreq
set output 'loops_sensitivity.svg'
set title 'Sensitivity S = 1/(1+L) and complementary T = L/(1+L)'
set xlabel 'f [Hz]'
set ylabel 'magnitude [dB]'
set yrange [-60:30]
plot 'loops/pi_bode.csv' skip 1 using 1:7 with lines lw 1.5 title 'PI |S|', 'loops/pi_bode.csv' skip 1 using 1:8 with lines lw 1.5 dt 2 title 'PI |T|', 'loops/smc_bode.csv' skip 1 using 1:7 with lines lw 1.5 title 'SMC |S|', 'loops/smc_bode.csv' skip 1 using 1:8 with lines lw 1.5 dt 2 title 'SMC |T|', 'loops/pi_tuned_bode.csv' skip 1 using 1:7 with lines lw 1.5 title 'PI tuned |S|', 'loops/pi_tuned_bode.csv' skip 1 using 1:8 with lines lw 1.5 dt 2 title 'PI tuned |T|', 'loops/smc_tuned_bode.csv' skip 1 using 1:7 with lines lw 1.5 title 'SMC tuned |S|', 'loops/smc_tuned_bode.csv' skip 1 using 1:8 with lines lw 1.5 dt 2 title 'SMC tuned |T|'
set output 'loops_nyquist.svg'
unset logscale x
set format x '%g'
set title 'Nyquist: L(e^{jωTs}), unit circle and -1 (clipped)'
set xlabel 'Re L'
set ylabel 'Im L'
set size ratio -1
set xrange [-3:2]
set yrange [-2.5:2.5]
set parametric
set trange [0:2*pi]
plot cos(t), sin(t) with lines dt 2 lc rgb 'gray' title 'unit circle', 'loops/pi_bode.csv' skip 1 using 5:6 with lines lw 1.5 title 'PI', 'loops/pi_bode.csv' skip 1 using 5:(-$6) with lines lw 1 dt 3 notitle, 'loops/smc_bode.csv' skip 1 using 5:6 with lines lw 1.5 title 'SMC', 'loops/smc_bode.csv' skip 1 using 5:(-$6) with lines lw 1 dt 3 notitle, 'loops/pi_tuned_bode.csv' skip 1 using 5:6 with lines lw 1.5 title 'PI tuned', 'loops/pi_tuned_bode.csv' skip 1 using 5:(-$6) with lines lw 1 dt 3 notitle, 'loops/smc_tuned_bode.csv' skip 1 using 5:6 with lines lw 1.5 title 'SMC tuned', 'loops/smc_tuned_bode.csv' skip 1 using 5:(-$6) with lines lw 1 dt 3 notitle, '+' using (-1):(0) with points pt 2 ps 2 lc rgb 'red' title '-1'
unset parametric
