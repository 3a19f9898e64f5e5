set terminal svg size 1200,560 dynamic enhanced font 'Sans,11' background rgb 'white'
set datafile separator ','
set grid
set key below
set datafile separator ','
set output 'contest.svg'
set multiplot layout 1,2 title 'The contest: every design on the held-out plants, P(spec) with its 95 % CI against the median cost'
set logscale x
set format x '10^{%L}'
set xlabel 'median cost over the trackable draws (log scale)'
set ylabel 'P(spec met) [%]'
set grid
set key inside left center vertical box opaque
set yrange [-5:105]
set object 1 rect from 4.14771553349755e-05,80 to 0.0004923772816835631,100 fs empty border lc rgb '#888888' dt 2
set title 'every design (dashed: the zoom on the right)'
plot 'contest.csv' index 0 using 3:4:5:6 with yerrorbars pt 7 ps 1.2 lw 1.5 lc rgb '#4477aa' title 'PI', '' index 0 using 3:4:($7 == 0 ? stringcolumn(1) : '') with labels offset char 0.8,0.6 left font ',9' tc rgb '#4477aa' notitle, 'contest.csv' index 1 using 3:4:5:6 with yerrorbars pt 7 ps 1.2 lw 1.5 lc rgb '#ee6677' title 'SMC', '' index 1 using 3:4:($7 == 0 ? stringcolumn(1) : '') with labels offset char 0.8,0.6 left font ',9' tc rgb '#ee6677' notitle, 'contest.csv' index 2 using 3:4:5:6 with yerrorbars pt 7 ps 1.2 lw 1.5 lc rgb '#228833' title 'ISMC', '' index 2 using 3:4:($7 == 0 ? stringcolumn(1) : '') with labels offset char 0.8,0.6 left font ',9' tc rgb '#228833' notitle, 'contest.csv' index 3 using 3:4:5:6 with yerrorbars pt 7 ps 1.2 lw 1.5 lc rgb '#aa3377' title 'STA', '' index 3 using 3:4:($7 == 0 ? stringcolumn(1) : '') with labels offset char 0.8,0.6 left font ',9' tc rgb '#aa3377' notitle
unset object 1
set title 'the leading designs (within 8 points of the best P(spec))'
set xrange [4.14771553349755e-05:0.0004923772816835631]
set yrange [80:100]
set format x '%.0e'
set xtics (5e-05, 0.0001, 0.0002)
unset key
plot 'contest.csv' index 0 using 3:4:5:6 with yerrorbars pt 7 ps 1.2 lw 1.5 lc rgb '#4477aa' notitle, '' index 0 using 3:6:($7 == 1 ? stringcolumn(1) : '') with labels rotate by 70 offset char 0,0.6 left font ',9' tc rgb '#4477aa' notitle, 'contest.csv' index 1 using 3:4:5:6 with yerrorbars pt 7 ps 1.2 lw 1.5 lc rgb '#ee6677' notitle, '' index 1 using 3:6:($7 == 1 ? stringcolumn(1) : '') with labels rotate by 70 offset char 0,0.6 left font ',9' tc rgb '#ee6677' notitle, 'contest.csv' index 2 using 3:4:5:6 with yerrorbars pt 7 ps 1.2 lw 1.5 lc rgb '#228833' notitle, '' index 2 using 3:6:($7 == 1 ? stringcolumn(1) : '') with labels rotate by 70 offset char 0,0.6 left font ',9' tc rgb '#228833' notitle, 'contest.csv' index 3 using 3:4:5:6 with yerrorbars pt 7 ps 1.2 lw 1.5 lc rgb '#aa3377' notitle, '' index 3 using 3:6:($7 == 1 ? stringcolumn(1) : '') with labels rotate by 70 offset char 0,0.6 left font ',9' tc rgb '#aa3377' notitle
unset multiplot
