set terminal svg size 1200,560 dynamic enhanced font 'Sans,11' background rgb 'white'
set datafile separator ','
set grid
set key below
set datafile separator ','
set output 'contest_link.svg'
set multiplot layout 1,2 title 'The contest on the link: every design on the held-out plants, P(spec) with its 95 % CI against the median cost'
set logscale x
set format x '10^{%L}'
set xlabel 'median link cost over the trackable draws (log scale)'
set ylabel 'P(link spec met) [%]'
set grid
set key inside left center vertical box opaque
set yrange [-5:105]
set object 1 rect from 0.00027453808219204365,89 to 0.04629936369812931,100 fs empty border lc rgb '#888888' dt 2
set title 'every design (dashed: the zoom on the right)'
plot 'contest_link.csv' index 0 using 3:4:5:6 with yerrorbars pt 7 ps 1.2 lw 1.5 lc rgb '#4477aa' title 'PI', '' index 0 using 3:4:($7 == 0 ? stringcolumn(1) : '') with labels offset char 0.8,0.6 left font ',9' tc rgb '#4477aa' notitle, 'contest_link.csv' index 1 using 3:4:5:6 with yerrorbars pt 7 ps 1.2 lw 1.5 lc rgb '#ee6677' title 'SMC', '' index 1 using 3:4:($7 == 0 ? stringcolumn(1) : '') with labels offset char 0.8,0.6 left font ',9' tc rgb '#ee6677' notitle, 'contest_link.csv' index 2 using 3:4:5:6 with yerrorbars pt 7 ps 1.2 lw 1.5 lc rgb '#228833' title 'ISMC', '' index 2 using 3:4:($7 == 0 ? stringcolumn(1) : '') with labels offset char 0.8,0.6 left font ',9' tc rgb '#228833' notitle, 'contest_link.csv' index 3 using 3:4:5:6 with yerrorbars pt 7 ps 1.2 lw 1.5 lc rgb '#aa3377' title 'STA', '' index 3 using 3:4:($7 == 0 ? stringcolumn(1) : '') with labels offset char 0.8,0.6 left font ',9' tc rgb '#aa3377' notitle, 'contest_link.csv' index 4 using 3:4:5:6 with yerrorbars pt 7 ps 1.2 lw 1.5 lc rgb '#ccbb44' title 'PDG', '' index 4 using 3:4:($7 == 0 ? stringcolumn(1) : '') with labels offset char 0.8,0.6 left font ',9' tc rgb '#ccbb44' notitle, 'contest_link.csv' index 5 using 3:4:5:6 with yerrorbars pt 7 ps 1.2 lw 1.5 lc rgb '#66ccee' title 'SFB', '' index 5 using 3:4:($7 == 0 ? stringcolumn(1) : '') with labels offset char 0.8,0.6 left font ',9' tc rgb '#66ccee' notitle, 'contest_link.csv' index 6 using 3:4:5:6 with yerrorbars pt 7 ps 1.2 lw 1.5 lc rgb '#555555' title 'Composite', '' index 6 using 3:4:($7 == 0 ? stringcolumn(1) : '') with labels offset char 0.8,0.6 left font ',9' tc rgb '#555555' notitle
unset object 1
set title 'the leading designs (within 8 points of the best P(spec))'
set xrange [0.00027453808219204365:0.04629936369812931]
set yrange [89:100]
set format x '%.0e'
set xtics (0.0005, 0.001, 0.002, 0.005, 0.01, 0.02)
unset key
plot 'contest_link.csv' index 0 using 3:4:5:6 with yerrorbars pt 7 ps 1.2 lw 1.5 lc rgb '#4477aa' notitle, '' index 0 using 3:6:($7 == 1 ? stringcolumn(1) : '') with labels rotate by 70 offset char 0,0.6 left font ',9' tc rgb '#4477aa' notitle, 'contest_link.csv' index 1 using 3:4:5:6 with yerrorbars pt 7 ps 1.2 lw 1.5 lc rgb '#ee6677' notitle, '' index 1 using 3:6:($7 == 1 ? stringcolumn(1) : '') with labels rotate by 70 offset char 0,0.6 left font ',9' tc rgb '#ee6677' notitle, 'contest_link.csv' index 2 using 3:4:5:6 with yerrorbars pt 7 ps 1.2 lw 1.5 lc rgb '#228833' notitle, '' index 2 using 3:6:($7 == 1 ? stringcolumn(1) : '') with labels rotate by 70 offset char 0,0.6 left font ',9' tc rgb '#228833' notitle, 'contest_link.csv' index 3 using 3:4:5:6 with yerrorbars pt 7 ps 1.2 lw 1.5 lc rgb '#aa3377' notitle, '' index 3 using 3:6:($7 == 1 ? stringcolumn(1) : '') with labels rotate by 70 offset char 0,0.6 left font ',9' tc rgb '#aa3377' notitle, 'contest_link.csv' index 4 using 3:4:5:6 with yerrorbars pt 7 ps 1.2 lw 1.5 lc rgb '#ccbb44' notitle, '' index 4 using 3:6:($7 == 1 ? stringcolumn(1) : '') with labels rotate by 70 offset char 0,0.6 left font ',9' tc rgb '#ccbb44' notitle, 'contest_link.csv' index 5 using 3:4:5:6 with yerrorbars pt 7 ps 1.2 lw 1.5 lc rgb '#66ccee' notitle, '' index 5 using 3:6:($7 == 1 ? stringcolumn(1) : '') with labels rotate by 70 offset char 0,0.6 left font ',9' tc rgb '#66ccee' notitle, 'contest_link.csv' index 6 using 3:4:5:6 with yerrorbars pt 7 ps 1.2 lw 1.5 lc rgb '#555555' notitle, '' index 6 using 3:6:($7 == 1 ? stringcolumn(1) : '') with labels rotate by 70 offset char 0,0.6 left font ',9' tc rgb '#555555' notitle
unset multiplot
