# SPDX-License-Identifier: GPL-3.0-or-later
# flexarm trace plots (gnuplot >= 5, pngcairo).
#   gnuplot -e "trace='out/demo/trace.csv'; outdir='out/demo'" scripts/plot.gp
# Writes outdir/tip.png, motor.png, current.png, deflection.png and overview.png.
if (!exists("trace")) trace = 'trace.csv'
if (!exists("outdir")) outdir = '.'
if (!exists("title")) title = trace

set datafile separator ','
set key autotitle columnhead
set grid
set xlabel 'time [s]'
ms(c) = 1000.0 * column(c)

set terminal pngcairo size 900,500 enhanced font 'sans,10'

set output outdir.'/tip.png'
set title title.': tip position'
set ylabel 'angle [mrad]'
plot trace using 't_s':(ms('theta_ref_rad')) with lines lw 2 dt 2 title 'desired P_p', \
     ''    using 't_s':(ms('theta_nr_rad')) with lines lw 1 title 'reference {/Symbol q}_{nr}', \
     ''    using 't_s':(ms('tip_rad')) with lines lw 2 title 'tip {/Symbol q}_n'

set output outdir.'/motor.png'
set title title.': motor angle'
plot trace using 't_s':(ms('theta_mr_rad')) with steps lw 1 title 'reference {/Symbol q}_{mr}', \
     ''    using 't_s':(ms('theta_m_rad')) with lines lw 2 title 'motor {/Symbol q}_m', \
     ''    using 't_s':(ms('tip_rad')) with lines lw 1 title 'tip {/Symbol q}_n'

set output outdir.'/current.png'
set title title.': motor current'
set ylabel 'current [A]'
plot trace using 't_s':'current_cmd_A' with steps lw 1 title 'commanded', \
     ''    using 't_s':'current_A' with steps lw 2 title 'applied (saturated)', \
     ''    using 't_s':'i_comp_A' with steps lw 1 title 'compensation i_c'

set output outdir.'/deflection.png'
set title title.': deflection {/Symbol q}_m - {/Symbol q}_n'
set ylabel 'deflection [mrad]'
plot trace using 't_s':(ms('deflection_rad')) with lines lw 2 title 'deflection'

set terminal pngcairo size 1000,900 enhanced font 'sans,9'
set output outdir.'/overview.png'
set multiplot layout 2,2 title title
set title 'tip'; set ylabel 'mrad'
plot trace using 't_s':(ms('theta_ref_rad')) with lines dt 2 title 'desired', '' using 't_s':(ms('tip_rad')) with lines lw 2 title 'tip'
set title 'motor'
plot trace using 't_s':(ms('theta_mr_rad')) with steps title '{/Symbol q}_{mr}', '' using 't_s':(ms('theta_m_rad')) with lines lw 2 title '{/Symbol q}_m'
set title 'current'; set ylabel 'A'
plot trace using 't_s':'current_A' with steps lw 2 title 'applied'
set title 'deflection'; set ylabel 'mrad'
plot trace using 't_s':(ms('deflection_rad')) with lines lw 2 title '{/Symbol q}_m - {/Symbol q}_n'
unset multiplot
