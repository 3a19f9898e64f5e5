set terminal svg size 900,380 dynamic enhanced font 'Sans,11' background rgb 'white'
set datafile separator ','
set grid
set key below
set datafile separator ','
set output 'three_phase/itae.svg'
set title 'Motor-side tracking (itae\_theta) of each design on each plant'
set style data histograms
set style histogram clustered gap 1
set style fill solid 0.8 border -1
set boxwidth 0.9
set logscale y
set ylabel 'itae\_theta [rad s^2] (log)'
set format y '10^{%L}'
set key inside top left
set grid ytics
plot 'three_phase/itae.csv' using 2:xtic(1) title 'DC-equivalent (section 1)' lc rgb '#4477aa', '' using 3 title 'three-phase, averaged current PI' lc rgb '#ee6677', '' using 4 title 'three-phase, hysteresis' lc rgb '#228833'
unset logscale y
set format y '%g'
set style data lines
set terminal svg size 900,380 dynamic enhanced font 'Sans,11' background rgb 'white'
set datafile separator ','
set grid
set key below
set output 'three_phase/torque.svg'
set title 'SMC, tuned: electromagnetic torque near peak speed'
set xlabel 't [s]'
set ylabel 'torque [N m]'
plot 'three_phase/torque.csv' skip 1 using 1:2 with lines lw 2 lc rgb '#4477aa' title 'DC-equivalent: K_t I', '' skip 1 using 1:3 with lines lw 1.5 lc rgb '#ee6677' title 'three-phase, averaged: T_e', '' skip 1 using 1:4 with lines lw 1 lc rgb '#228833' title 'three-phase, hysteresis: T_e'
