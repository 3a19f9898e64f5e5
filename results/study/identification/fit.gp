# Regenerate the figures with: gnuplot fit.gp (in this folder)
set terminal svg size 1000,920 dynamic enhanced font 'Sans,11' background rgb 'white'
set datafile separator ','
set grid
set key below
set key tmargin right horizontal
set xlabel 't [s]'
set output 'fit.svg'
set multiplot layout 4,1 title 'Measured and identified model'
set ylabel 'I [A]'
plot 'fit.csv' skip 1 every 7 using 1:3 with lines lw 1 lc rgb '#999999' title 'measured', '' skip 1 every 7 using 1:4 with lines lw 1.5 lc rgb '#d62728' title 'model'
set ylabel 'Omega [rad/s]'
plot 'fit.csv' skip 1 every 7 using 1:5 with lines lw 1 lc rgb '#999999' title 'measured', '' skip 1 every 7 using 1:6 with lines lw 1.5 lc rgb '#d62728' title 'model'
set ylabel 'theta [rad]'
plot 'fit.csv' skip 1 every 7 using 1:7 with lines lw 1 lc rgb '#999999' title 'measured', '' skip 1 every 7 using 1:8 with lines lw 1.5 lc rgb '#d62728' title 'model'
set ylabel 'q [rad]'
plot 'fit.csv' skip 1 every 7 using 1:9 with lines lw 1 lc rgb '#999999' title 'measured', '' skip 1 every 7 using 1:10 with lines lw 1.5 lc rgb '#d62728' title 'model'
unset multiplot
set output 'residuals.svg'
set key off
set multiplot layout 4,1 title 'Residuals, model - measured'
set ylabel 'I [A]'
plot 'fit.csv' skip 1 every 7 using 1:($4-$3) with lines lw 1 lc rgb '#1f77b4' title 'I'
set ylabel 'Omega [rad/s]'
plot 'fit.csv' skip 1 every 7 using 1:($6-$5) with lines lw 1 lc rgb '#1f77b4' title 'Omega'
set ylabel 'theta [rad]'
plot 'fit.csv' skip 1 every 7 using 1:($8-$7) with lines lw 1 lc rgb '#1f77b4' title 'theta'
set ylabel 'q [rad]'
plot 'fit.csv' skip 1 every 7 using 1:($10-$9) with lines lw 1 lc rgb '#1f77b4' title 'q'
unset multiplot
