# Regenerate the figures with: gnuplot plots.gp (in this folder)
set terminal svg size 1200,420 dynamic enhanced font 'Sans,11' background rgb 'white'
set datafile separator ','
set grid
set key below
set xlabel 't [s]'

set output 'speed.svg'
set multiplot layout 1,2 title 'Motor speed (paper fig. 5)'
set ylabel 'speed [rpm]'
lo = 1e300; hi = -1e300
stats 'pi/trajectory.csv' skip 1 using ($7*30/pi) nooutput
lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi
stats 'pi/trajectory.csv' skip 1 using ($8*30/pi) nooutput
lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi
stats 'smc/trajectory.csv' skip 1 using ($7*30/pi) nooutput
lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi
stats 'smc/trajectory.csv' skip 1 using ($8*30/pi) nooutput
lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi
pad = 0.05 * (hi - lo) + 1e-12
set yrange [lo - pad : hi + pad]
set title 'PI'
plot 'pi/trajectory.csv' skip 1 every 5 using 1:($7*30/pi) with lines lw 1.5 title 'Ω_{ref}', 'pi/trajectory.csv' skip 1 every 5 using 1:($8*30/pi) with lines lw 1.5 title 'Ω'
set title 'SMC'
plot 'smc/trajectory.csv' skip 1 every 5 using 1:($7*30/pi) with lines lw 1.5 title 'Ω_{ref}', 'smc/trajectory.csv' skip 1 every 5 using 1:($8*30/pi) with lines lw 1.5 title 'Ω'
unset multiplot
set autoscale y

set output 'position.svg'
set multiplot layout 1,2 title 'Position (paper fig. 6)'
set ylabel 'angle [rad]'
lo = 1e300; hi = -1e300
stats 'pi/trajectory.csv' skip 1 using 2 nooutput
lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi
stats 'pi/trajectory.csv' skip 1 using 3 nooutput
lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi
stats 'pi/trajectory.csv' skip 1 using ($6/74) nooutput
lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi
stats 'smc/trajectory.csv' skip 1 using 2 nooutput
lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi
stats 'smc/trajectory.csv' skip 1 using 3 nooutput
lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi
stats 'smc/trajectory.csv' skip 1 using ($6/74) nooutput
lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi
pad = 0.05 * (hi - lo) + 1e-12
set yrange [lo - pad : hi + pad]
set title 'PI'
plot 'pi/trajectory.csv' skip 1 every 5 using 1:2 with lines lw 1.5 title 'q_{ref}', 'pi/trajectory.csv' skip 1 every 5 using 1:3 with lines lw 1.5 title 'q (link)', 'pi/trajectory.csv' skip 1 every 5 using 1:($6/74) with lines lw 1.5 title 'θ/N (motor)'
set title 'SMC'
plot 'smc/trajectory.csv' skip 1 every 5 using 1:2 with lines lw 1.5 title 'q_{ref}', 'smc/trajectory.csv' skip 1 every 5 using 1:3 with lines lw 1.5 title 'q (link)', 'smc/trajectory.csv' skip 1 every 5 using 1:($6/74) with lines lw 1.5 title 'θ/N (motor)'
unset multiplot
set autoscale y

set output 'position_error.svg'
set multiplot layout 1,2 title 'Position error (paper fig. 7)'
set ylabel 'error [rad]'
lo = 1e300; hi = -1e300
stats 'pi/trajectory.csv' skip 1 using ($2-$3) nooutput
lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi
stats 'pi/trajectory.csv' skip 1 using (($5-$6)/74) nooutput
lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi
stats 'smc/trajectory.csv' skip 1 using ($2-$3) nooutput
lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi
stats 'smc/trajectory.csv' skip 1 using (($5-$6)/74) nooutput
lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi
lo = -0.08 < lo ? -0.08 : lo; hi = 0.08 > hi ? 0.08 : hi
lo = -0.08 < lo ? -0.08 : lo; hi = 0.08 > hi ? 0.08 : hi
pad = 0.05 * (hi - lo) + 1e-12
set yrange [lo - pad : hi + pad]
set title 'PI'
plot 'pi/trajectory.csv' skip 1 every 5 using 1:($2-$3) with lines lw 1.5 title 'q_{ref} - q (link)', 'pi/trajectory.csv' skip 1 every 5 using 1:(($5-$6)/74) with lines lw 1.5 title '(θ_{ref} - θ)/N (motor)', 0.08 with lines dt 3 lw 1.5 lc rgb '#000000' title 'spec: |q_{ref} - q| ≤ 0.08 rad', -0.08 with lines dt 3 lw 1.5 lc rgb '#000000' notitle
set title 'SMC'
plot 'smc/trajectory.csv' skip 1 every 5 using 1:($2-$3) with lines lw 1.5 title 'q_{ref} - q (link)', 'smc/trajectory.csv' skip 1 every 5 using 1:(($5-$6)/74) with lines lw 1.5 title '(θ_{ref} - θ)/N (motor)', 0.08 with lines dt 3 lw 1.5 lc rgb '#000000' title 'spec: |q_{ref} - q| ≤ 0.08 rad', -0.08 with lines dt 3 lw 1.5 lc rgb '#000000' notitle
unset multiplot
set autoscale y

set output 'motor_error.svg'
set multiplot layout 1,2 title 'Motor position error, referred to the link (fig. 7 magnified)'
set ylabel 'error [mrad]'
lo = 1e300; hi = -1e300
stats 'pi/trajectory.csv' skip 1 using (1000*($5-$6)/74) nooutput
lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi
stats 'smc/trajectory.csv' skip 1 using (1000*($5-$6)/74) nooutput
lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi
pad = 0.05 * (hi - lo) + 1e-12
set yrange [lo - pad : hi + pad]
set title 'PI'
plot 'pi/trajectory.csv' skip 1 every 5 using 1:(1000*($5-$6)/74) with lines lw 1.5 title '(θ_{ref} - θ)/N'
set title 'SMC'
plot 'smc/trajectory.csv' skip 1 every 5 using 1:(1000*($5-$6)/74) with lines lw 1.5 title '(θ_{ref} - θ)/N'
unset multiplot
set autoscale y

set output 'speed_error.svg'
set multiplot layout 1,2 title 'Speed error (paper fig. 8)'
set ylabel 'error [rpm]'
lo = 1e300; hi = -1e300
stats 'pi/trajectory.csv' skip 1 using (($7-$8)*30/pi) nooutput
lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi
stats 'smc/trajectory.csv' skip 1 using (($7-$8)*30/pi) nooutput
lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi
pad = 0.05 * (hi - lo) + 1e-12
set yrange [lo - pad : hi + pad]
set title 'PI'
plot 'pi/trajectory.csv' skip 1 every 5 using 1:(($7-$8)*30/pi) with lines lw 1.5 title 'Ω_{ref} - Ω'
set title 'SMC'
plot 'smc/trajectory.csv' skip 1 every 5 using 1:(($7-$8)*30/pi) with lines lw 1.5 title 'Ω_{ref} - Ω'
unset multiplot
set autoscale y

set output 'torque.svg'
set multiplot layout 1,2 title 'Electromagnetic torque (paper fig. 9)'
set ylabel 'torque [N m]'
lo = 1e300; hi = -1e300
stats 'pi/trajectory.csv' skip 1 using 12 nooutput
lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi
stats 'pi/trajectory.csv' skip 1 using (0.0382*$10) nooutput
lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi
stats 'smc/trajectory.csv' skip 1 using 12 nooutput
lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi
stats 'smc/trajectory.csv' skip 1 using (0.0382*$10) nooutput
lo = STATS_min < lo ? STATS_min : lo; hi = STATS_max > hi ? STATS_max : hi
lo = -0.3056 < lo ? -0.3056 : lo; hi = 0.3056 > hi ? 0.3056 : hi
lo = -0.3056 < lo ? -0.3056 : lo; hi = 0.3056 > hi ? 0.3056 : hi
pad = 0.05 * (hi - lo) + 1e-12
set yrange [lo - pad : hi + pad]
set title 'PI'
plot 'pi/trajectory.csv' skip 1 every 5 using 1:12 with lines lw 1.5 title 'T* (command)', 'pi/trajectory.csv' skip 1 every 5 using 1:(0.0382*$10) with lines lw 1.5 title 'K_t I (electromagnetic)', 0.3056 with lines dt 3 lw 1.5 lc rgb '#000000' title 'spec: |I| ≤ 8 A', -0.3056 with lines dt 3 lw 1.5 lc rgb '#000000' notitle
set title 'SMC'
plot 'smc/trajectory.csv' skip 1 every 5 using 1:12 with lines lw 1.5 title 'T* (command)', 'smc/trajectory.csv' skip 1 every 5 using 1:(0.0382*$10) with lines lw 1.5 title 'K_t I (electromagnetic)', 0.3056 with lines dt 3 lw 1.5 lc rgb '#000000' title 'spec: |I| ≤ 8 A', -0.3056 with lines dt 3 lw 1.5 lc rgb '#000000' notitle
unset multiplot
set autoscale y
