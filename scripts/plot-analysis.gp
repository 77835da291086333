# SPDX-License-Identifier: GPL-3.0-or-later
# flexarm analysis plots (gnuplot >= 5, pngcairo), from the files of `flexarm-run analyze`.
#   gnuplot -e "dir='out/two_mass_scheme1'" scripts/plot-analysis.gp
# Writes dir/loop_gain.png, closed_loop.png, sensitivities.png, polezero.png, snr.png,
# rho.png (Fig. 58), lambda.png (Fig. 59) and tau_open.png (Fig. 57).
if (!exists("dir")) dir = '.'
if (!exists("outdir")) outdir = dir   # where the PNGs go (flexarm-run: a private directory, renamed from)
load dir.'/labels.gp'          # config_name (escaped for enhanced text), periods, margins

set datafile separator ','
set key autotitle columnhead
set grid
set logscale x
set autoscale xfix
set format x '10^{%L}'
set xlabel 'frequency {/Symbol w} [rad/s]'
set terminal pngcairo size 1000,700 enhanced font 'sans,10'
f(n) = dir.'/'.n
o(n) = outdir.'/'.n

# ---- loop gains with the margins
set output o('loop_gain.png')
set multiplot layout 2,2 title config_name.': loop gain L at the two breaks (margins marked)'
do for [b in "inner outer"] {
    file = f('loop_'.b.'.csv')
    gm = value(b.'_gm_db'); gw = value(b.'_gm_w'); hg = value(b.'_has_gm')
    pm = value(b.'_pm_deg'); pw = value(b.'_pm_w'); hp = value(b.'_has_pm')
    per = b eq 'inner' ? T_inner_ms : T_outer_ms
    where = b eq 'inner' ? 'current break, inner loop alone ({/Symbol q}_{mr} held)' : '{/Symbol q}_{mr} break, real inner loop inside'
    set title where.sprintf(' (T = %g ms)', per)
    set ylabel '|L| [dB]'
    unset arrow; unset label
    if (hg) { set arrow from gw, graph 0 to gw, graph 1 nohead dt 2 lc rgb 'red'; \
              set label sprintf('GM %.2f dB', gm) at gw, graph 0.9 offset 1,0 tc rgb 'red' }
    if (hp) { set arrow from pw, graph 0 to pw, graph 1 nohead dt 3 lc rgb 'blue'; \
              set label sprintf('PM %.1f°', pm) at pw, graph 0.8 offset 1,0 tc rgb 'blue' }
    plot file using 1:2 with lines lw 2 notitle, 0 with lines lc rgb 'gray' notitle
    set ylabel 'phase of L [deg]'
    set title where.' - phase (gray: odd multiples of 180°)'
    plot file using 1:3 with lines lw 2 notitle, for [k=-4:3] (2 * k + 1) * 180 with lines lc rgb 'gray' notitle
}
unset multiplot
unset arrow; unset label

# ---- closed-loop tip response to the reference
set output o('closed_loop.png')
set multiplot layout 2,1 title config_name.': closed-loop tip response {/Symbol q}_n/{/Symbol q}_{nr} (feedback path, outer period)'
set ylabel 'magnitude [dB] (rad/rad)'
set title 'magnitude'
plot f('closed_loop.csv') using 1:'ref_db' with lines lw 2 notitle
set ylabel 'phase [deg]'
set title 'phase'
plot f('closed_loop.csv') using 1:'ref_phase_deg' with lines lw 2 notitle
unset multiplot

# ---- sensitivities to the tip
set output o('sensitivities.png')
set multiplot layout 2,2 title config_name.': from each disturbance to the tip angle {/Symbol q}_n'
set title 'motor disturbance {/Symbol d}_1 on {/Symbol q}_{mr} (eq. 74)'
set ylabel '|{/Symbol q}_n/{/Symbol d}_1| [dB] (rad/rad)'
plot f('closed_loop.csv') using 1:'motor_dist_db' with lines lw 2 notitle
set title 'tip disturbance (angular acceleration of the tip mass)'
set ylabel '|{/Symbol q}_n/a_{tip}| [dB] (rad/(rad/s^2))'
plot f('closed_loop.csv') using 1:'tip_dist_db' with lines lw 2 notitle
set title 'friction torque F against the motor'
set ylabel '|{/Symbol q}_n/F| [dB] (rad/(N m))'
plot f('closed_loop.csv') using 1:'friction_db' with lines lw 2 notitle
set title 'tip sensor noise'
set ylabel '|{/Symbol q}_n/noise| [dB] (rad/rad)'
plot f('closed_loop.csv') using 1:'noise_db' with lines lw 2 notitle
unset multiplot

# ---- pole-zero maps
set terminal pngcairo size 1000,1000 enhanced font 'sans,10'
set output o('polezero.png')
unset logscale x
set format x '%g'
set autoscale x
pz = f('polezero.csv')
is(set, kind) = (strcol(1) eq set && strcol(2) eq kind)
# the view of each z-plane map: the unit circle and every pole and zero
set autoscale xy
stats pz using (strcol(1) eq 'loop' ? sqrt($3**2 + $4**2) : NaN) nooutput
Rl = STATS_max > 1.15 ? 1.1 * STATS_max : 1.15
stats pz using (strcol(1) eq 'inner' ? sqrt($3**2 + $4**2) : NaN) nooutput
Ri = STATS_max > 1.15 ? 1.1 * STATS_max : 1.15
set multiplot layout 2,2 title config_name.': poles (x) and zeros (o)'
set size ratio -1
set parametric
set trange [0:2*pi]
set xlabel 'Re z'
set ylabel 'Im z'
do for [view in "full slow"] {
    if (view eq 'full') { set xrange [-Rl:Rl]; set yrange [-Rl:Rl];         set title 'whole loop, z-plane (outer period; zeros of tip per reference)' }
    if (view eq 'slow') { set xrange [0.6:1.1]; set yrange [-0.25:0.25];         set title 'whole loop near z = 1 (the slow modes)' }
    plot cos(t), sin(t) with lines lc rgb 'gray' notitle, \
         pz using (is('loop', 'pole') ? $3 : NaN):4 with points pt 2 ps 1.5 lw 2 lc rgb 'red' title 'poles', \
         '' using (is('loop', 'zero') ? $3 : NaN):4 with points pt 6 ps 1.5 lw 2 lc rgb 'blue' title 'zeros'
}
set xrange [-Ri:Ri]; set yrange [-Ri:Ri]
set title 'inner loop alone, z-plane (inner period; {/Symbol q}_m per {/Symbol q}_{mr})'
plot cos(t), sin(t) with lines lc rgb 'gray' notitle, \
     pz using (is('inner', 'pole') ? $3 : NaN):4 with points pt 2 ps 1.5 lw 2 lc rgb 'red' title 'poles', \
     '' using (is('inner', 'zero') ? $3 : NaN):4 with points pt 6 ps 1.5 lw 2 lc rgb 'blue' title 'zeros'
unset parametric
set autoscale xy
stats pz using (strcol(1) eq 'arm' ? $3 : NaN) nooutput
xlo = STATS_min < -1 ? 1.1 * STATS_min : -1; xhi = STATS_max > 1 ? 1.1 * STATS_max : 1
stats pz using (strcol(1) eq 'arm' ? $4 : NaN) nooutput
ylo = STATS_min < -1 ? 1.1 * STATS_min : -1; yhi = STATS_max > 1 ? 1.1 * STATS_max : 1
set xrange [xlo:xhi]
set yrange [ylo:yhi]
set size ratio 0
set xlabel 'Re s [1/s]'
set ylabel 'Im s [rad/s]'
set title 'arm g_n(s), s-plane (motor angle to tip)'
plot pz using (is('arm', 'pole') ? $3 : NaN):4 with points pt 2 ps 1.5 lw 2 lc rgb 'red' title 'poles', \
     '' using (is('arm', 'zero') ? $3 : NaN):4 with points pt 6 ps 1.5 lw 2 lc rgb 'blue' title 'zeros'
unset multiplot
set offsets 0, 0, 0, 0
set size noratio
set terminal pngcairo size 1000,700 enhanced font 'sans,10'

set logscale x
set autoscale xfix
set format x '10^{%L}'
set xlabel 'frequency {/Symbol w} [rad/s]'

# ---- §2.2
set output o('snr.png')
set multiplot layout 2,1 title config_name.': §2.2, nested loops against the standard single loop'
set title 'signal-to-noise ratio (eq. 8): tip per reference over tip per current disturbance {/Symbol e}'
set ylabel 'ratio [dB] (A/rad)'
plot f('snr.csv') using 1:'nested_snr_db' with lines lw 2 title 'nested (eq. 10)', \
     ''           using 1:'standard_snr_db' with lines lw 2 title 'standard, k_{c1} (eq. 12)'
set title 'sensitivity of the tip response to the viscous coefficient V (eq. 13)'
set ylabel '|S_{L,V}| [dB]'
plot f('snr.csv') using 1:'nested_sv_db' with lines lw 2 title 'nested (eq. 17)', \
     ''           using 1:'standard_sv_db' with lines lw 2 title 'standard (eq. 18)'
unset multiplot

# ---- §7
set terminal pngcairo size 900,500 enhanced font 'sans,10'
set logscale y
set format y '%g'
set autoscale x
set autoscale xfix
# at least 0.5 .. 2 (ρ = 1 everywhere for one mode, §7.4.1)
set autoscale y
stats f('seven.csv') using 'rho21':'rho31' nooutput
lo = STATS_min_x < STATS_min_y ? STATS_min_x : STATS_min_y; hi = STATS_max_x > STATS_max_y ? STATS_max_x : STATS_max_y
stats f('seven.csv') using 'rho32':'lambda32' nooutput
lo = STATS_min_x < lo ? STATS_min_x : lo; hi = STATS_max_x > hi ? STATS_max_x : hi
lo = STATS_min_y < lo ? STATS_min_y : lo; hi = STATS_max_y > hi ? STATS_max_y : hi
stats f('seven.csv') using 'lambda31':'lambda21' nooutput
lo = STATS_min_x < lo ? STATS_min_x : lo; hi = STATS_max_x > hi ? STATS_max_x : hi
lo = STATS_min_y < lo ? STATS_min_y : lo; hi = STATS_max_y > hi ? STATS_max_y : hi
set yrange [(lo < 0.5 ? 0.8 * lo : 0.5):(hi > 2 ? 1.25 * hi : 2)]
set output o('rho.png')
set title config_name.': §7, motor-position disturbance ({/Symbol r}_{i,j}, eqs. 78-80; Fig. 58) and inner-loop dynamics ({/Symbol t}_{i,j}, eq. 89)'
set ylabel 'magnitude [1] (< 1: scheme i is better)'
plot f('seven.csv') using 1:'rho21' with lines lw 2 title '|{/Symbol r}_{2,1}|', \
     '' using 1:'rho31' with lines lw 2 title '|{/Symbol r}_{3,1}|', \
     '' using 1:'rho32' with lines lw 2 title '|{/Symbol r}_{3,2}|', \
     '' using 1:'tau21' every 20 with points pt 6 title '|{/Symbol t}_{2,1}|', \
     '' using 1:'tau31' every 20 with points pt 6 title '|{/Symbol t}_{3,1}|', \
     '' using 1:'tau32' every 20 with points pt 6 title '|{/Symbol t}_{3,2}|', \
     1 with lines lc rgb 'gray' notitle
set output o('lambda.png')
set title config_name.': §7, payload changes ({/Symbol l}_{i,j}, eqs. 94-95; Fig. 59)'
plot f('seven.csv') using 1:'lambda21' with lines lw 2 title '|{/Symbol l}_{2,1}|', \
     '' using 1:'lambda31' with lines lw 2 title '|{/Symbol l}_{3,1}|', \
     '' using 1:'lambda32' with lines lw 2 title '|{/Symbol l}_{3,2}|', \
     1 with lines lc rgb 'gray' notitle
set output o('tau_open.png')
set autoscale y
set title config_name.': §7, inner-loop dynamics in open loop ({/Symbol t}_{2,1}, eqs. 84-85; Fig. 57)'
plot f('seven.csv') using 1:'tau21_open' with lines lw 2 title '|{/Symbol t}_{2,1}| open loop', \
     1 with lines lc rgb 'gray' notitle

# ---- input shapers: residual vibration against the frequency error
unset logscale
set format x '%g'
set format y '%g'
set autoscale xy
set autoscale xfix
set xlabel 'actual / designed modal frequency [1]'
set ylabel 'residual vibration [% of the unshaped]'
set output o('shaper.png')
set title config_name.': ZV, ZVD and EI shapers on the arm''s modes (Singer \& Seering): robustness to frequency error'
set arrow from 0.8, graph 0 to 0.8, graph 1 nohead dt 2 lc rgb 'gray'
set arrow from 1.2, graph 0 to 1.2, graph 1 nohead dt 2 lc rgb 'gray'
plot for [m=1:n_modes] f('shaper.csv') using 1:(100 * column(3 * m - 1)) with lines lw 2 dt m lc 1 title sprintf('ZV, mode %d', m), \
     for [m=1:n_modes] '' using 1:(100 * column(3 * m)) with lines lw 2 dt m lc 2 title sprintf('ZVD, mode %d', m), \
     for [m=1:n_modes] '' using 1:(100 * column(3 * m + 1)) with lines lw 2 dt m lc 3 title sprintf('EI, mode %d', m)
unset arrow
