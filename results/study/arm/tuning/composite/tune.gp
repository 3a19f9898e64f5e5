# Regenerate with: gnuplot tune.gp (in this folder)
set terminal svg size 760,420 dynamic enhanced font 'Sans,11' background rgb 'white'
set datafile separator ','
set grid
set key below
set output 'convergence.svg'
set title 'Convergence: best merit so far, per start'
set xlabel 'evaluation (within the start) [1]'
set ylabel 'merit [1]'
set logscale xy
set format y '%.0e'
plot 'convergence.csv' skip 1 using 1:2 with lines lw 1.5 title 'start 0', 'convergence.csv' skip 1 using 1:3 with lines lw 1.5 title 'start 1'
unset logscale xy
set format y '%g'
set terminal svg size 1200,840 dynamic enhanced font 'Sans,11' background rgb 'white'
set datafile separator ','
set grid
set key below
set output 'response.svg'
set multiplot layout 2,2 title 'Composite before and after tuning (config plant)'
set xlabel 't [s]'
set title 'Link angle, joint 1'
set ylabel 'angle [rad]'
plot 'default/trajectory.csv' skip 1 using 1:2 with lines lw 1.5 title 'q_{ref}', 'default/trajectory.csv' skip 1 using 1:4 with lines lw 1.5 title 'q, default gains', 'tuned/trajectory.csv' skip 1 using 1:4 with lines lw 1.5 title 'q, tuned gains'
set title 'Link position error: reference minus link angle, joint 1'
set ylabel 'error [mrad]'
plot 'default/trajectory.csv' skip 1 using 1:(1000*($2-$4)) with lines lw 1.5 title 'default gains', 'tuned/trajectory.csv' skip 1 using 1:(1000*($2-$4)) with lines lw 1.5 title 'tuned gains'
set title 'Link angle, joint 2'
set ylabel 'angle [rad]'
plot 'default/trajectory.csv' skip 1 using 1:3 with lines lw 1.5 title 'q_{ref}', 'default/trajectory.csv' skip 1 using 1:5 with lines lw 1.5 title 'q, default gains', 'tuned/trajectory.csv' skip 1 using 1:5 with lines lw 1.5 title 'q, tuned gains'
set title 'Link position error: reference minus link angle, joint 2'
set ylabel 'error [mrad]'
plot 'default/trajectory.csv' skip 1 using 1:(1000*($3-$5)) with lines lw 1.5 title 'default gains', 'tuned/trajectory.csv' skip 1 using 1:(1000*($3-$5)) with lines lw 1.5 title 'tuned gains'
unset multiplot
