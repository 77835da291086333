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
# rangefile='FILE' (optional): each panel's name and the x and y ranges gnuplot drew, one line
# each, appended (the CLI tests check that a plot shows its whole curve)
if (!exists("rangefile")) rangefile = ''
report(name) = rangefile eq '' ? '' : sprintf("set print rangefile append; print '%s x %.6g %.6g y %.6g %.6g'; set print", \
    name, GPVAL_X_MIN, GPVAL_X_MAX, GPVAL_Y_MIN, GPVAL_Y_MAX)

# ---- loop gains: a Bode diagram per break (magnitude above phase, one frequency axis), margins marked
set terminal pngcairo size 1200,850 enhanced font 'sans,10'
set output o('loop_gain.png')
set multiplot title config_name.': loop gain L at the two breaks, Bode diagrams (L = -T; the loop closes as 1 + L)'
unset key
col = 0
do for [b in "inner outer"] {
    file = f('loop_'.b.'.csv')
    gm = value(b.'_gm_db'); gw = value(b.'_gm_w'); hg = value(b.'_has_gm')
    pm = value(b.'_pm_deg'); pw = value(b.'_pm_w'); hp = value(b.'_has_pm')
    per = b eq 'inner' ? T_inner_ms : T_outer_ms
    where = b eq 'inner' ? 'current break, inner loop alone ({/Symbol q}_{mr} held)' : '{/Symbol q}_{mr} break, real inner loop inside'
    # the curve's own range: the frequencies, and the phase rounded out to 90° with the margins' references
    # (stats keeps to the ranges set: the last panel's are cleared first)
    set autoscale xy
    stats file using 1 nooutput
    wlo = STATS_min; whi = STATS_max
    stats file using 3 nooutput
    plo = STATS_min; phi = STATS_max
    # the phase at the two crossovers (the grid point nearest), and the odd multiple of 180° each refers to
    php = NaN; phg = NaN
    if (hp) { stats file using (abs(log($1 / pw))) nooutput; d = STATS_min; \
              stats file using (abs(log($1 / pw)) <= 1.0000001 * d ? $3 : NaN) nooutput; php = STATS_max }
    if (hg) { stats file using (abs(log($1 / gw))) nooutput; d = STATS_min; \
              stats file using (abs(log($1 / gw)) <= 1.0000001 * d ? $3 : NaN) nooutput; phg = STATS_max }
    odd(x) = 180 * (2 * floor((x - 180) / 360 + 0.5) + 1)
    refp = hp ? odd(php - pm) : NaN
    refg = hg ? odd(phg) : NaN
    if (hp) { plo = refp < plo ? refp : plo; phi = refp > phi ? refp : phi }
    if (hg) { plo = refg < plo ? refg : plo; phi = refg > phi ? refg : phi }
    ylo = 90 * floor(plo / 90.0 - 0.2); yhi = 90 * ceil(phi / 90.0 + 0.2)
    kmin = ceil((ylo / 180.0 - 1) / 2); kmax = floor((yhi / 180.0 - 1) / 2)
    xl = 0.07 + 0.5 * col; xr = xl + 0.40
    set lmargin at screen xl; set rmargin at screen xr
    set xrange [wlo:whi]
    unset arrow; unset label; unset object
    if (hp) { set arrow 1 from pw, graph 0 to pw, graph 1 nohead dt 2 lw 1.5 lc rgb '#1f77b4' }
    if (hg) { set arrow 2 from gw, graph 0 to gw, graph 1 nohead dt 2 lw 1.5 lc rgb '#d62728' }

    # magnitude
    set tmargin at screen 0.90; set bmargin at screen 0.51
    set title where.sprintf(' (T = %g ms)', per)
    unset xlabel
    set format x ''
    set autoscale y
    set ytics auto
    set ylabel '|L| [dB]'
    if (hg) { set arrow 3 from gw, 0 to gw, -gm heads size screen 0.008,25 lw 2 lc rgb '#d62728' front; \
              set label 3 sprintf('GM %.2f dB', gm) at gw, -gm / 2 offset 1,0 tc rgb '#d62728' front }
    set key top right box opaque samplen 2
    plot file using 1:2 with lines lw 2 lc rgb '#9400d3' title '|L|', \
         0 with lines lc rgb 'gray' notitle, \
         (hp ? NaN : 1/0) with lines dt 2 lw 1.5 lc rgb '#1f77b4' title (hp ? sprintf('gain crossover %.3g rad/s', pw) : ''), \
         (hg ? NaN : 1/0) with lines dt 2 lw 1.5 lc rgb '#d62728' title (hg ? sprintf('phase crossover %.3g rad/s', gw) : '')
    eval(report('loop_gain_'.b.'_mag'))
    unset key
    unset arrow 3; unset label 3

    # phase, on the same frequency axis
    set tmargin at screen 0.49; set bmargin at screen 0.09
    unset title
    set format x '10^{%L}'
    set xlabel 'frequency {/Symbol w} [rad/s]'
    set yrange [ylo:yhi]
    ystep = yhi - ylo > 720 ? 180 : 90
    set ytics ystep
    set ylabel 'phase of L [deg] (unwrapped)'
    if (hp) { set arrow 4 from pw, refp to pw, php heads size screen 0.008,25 lw 2 lc rgb '#1f77b4' front; \
              set label 4 sprintf('PM %.1f°', pm) at pw, (refp + php) / 2 offset 1,0 tc rgb '#1f77b4' front }
    if (hg) { set object 5 circle at gw, refg size screen 0.005 fc rgb '#d62728' fs solid front }
    plot file using 1:3 with lines lw 2 lc rgb '#9400d3' notitle, \
         for [k = kmin:kmax] (2 * k + 1) * 180 with lines lc rgb 'gray' notitle
    eval(report('loop_gain_'.b.'_phase'))
    unset arrow; unset label; unset object
    set autoscale y
    set ytics auto
    col = col + 1
}
unset multiplot
unset arrow; unset label; unset object
set lmargin; set rmargin; set tmargin; set bmargin
set format x '10^{%L}'
set xlabel 'frequency {/Symbol w} [rad/s]'
set autoscale x
set autoscale xfix
set key default
set key autotitle columnhead
set terminal pngcairo size 1000,700 enhanced font 'sans,10'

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
set autoscale xy
pz = f('polezero.csv')
is(set, kind) = (strcol(1) eq set && strcol(2) eq kind)
# the z-plane maps show |Re z|, |Im z| <= R: the unit circle stays readable. A root beyond it is
# drawn at the border, on its ray from 0, with an arrow pointing out to it and its value.
R = 1.3
Rb = 0.95 * R
beyond(set, kind) = is(set, kind) && (abs($3) > R || abs($4) > R)
bs(re, im) = Rb / (abs(re) > abs(im) ? abs(re) : abs(im))
labdir(re, im) = (im > 0 && abs(im) >= abs(re)) ? -1 : 1   # away from the top border
rootval(re, im) = abs(im) < 1e-9 * abs(re) ? sprintf('%.4g', re) : sprintf('%.3g%+.3gj', re, im)
do for [w in "loop inner"] {
    stats pz using (beyond(w, 'pole') || beyond(w, 'zero') ? 1 : 0) nooutput
    eval(sprintf('n_beyond_%s = %d', w, STATS_sum))
}
set multiplot layout 2,2 title config_name.': poles (x) and zeros (o); a root beyond the view is marked at the border with its value'
set size ratio -1
set parametric
set trange [0:2*pi]
set xlabel 'Re z'
set ylabel 'Im z'
set key top left opaque samplen 1
do for [view in "loop slow inner"] {
    w = view eq 'inner' ? 'inner' : 'loop'
    if (view eq 'loop')  { set xrange [-R:R]; set yrange [-R:R];          set title 'whole loop, z-plane (outer period; zeros of tip per reference)' }
    if (view eq 'slow')  { set xrange [0.6:1.1]; set yrange [-0.25:0.25]; set title 'whole loop near z = 1 (the slow modes)' }
    if (view eq 'inner') { set xrange [-R:R]; set yrange [-R:R];          set title 'inner loop alone, z-plane (inner period; {/Symbol q}_m per {/Symbol q}_{mr})' }
    nlab = 0   # the labels of the roots beyond, stacked one above the other (several on one ray)
    if (view eq 'slow') {
        plot cos(t), sin(t) with lines lc rgb 'gray' notitle, \
             pz using (is(w, 'pole') ? $3 : NaN):4 with points pt 2 ps 1.5 lw 2 lc rgb 'red' title 'poles', \
             '' using (is(w, 'zero') ? $3 : NaN):4 with points pt 6 ps 1.5 lw 2 lc rgb 'blue' title 'zeros'
    } else {
        plot cos(t), sin(t) with lines lc rgb 'gray' notitle, \
             pz using (is(w, 'pole') ? $3 : NaN):4 with points pt 2 ps 1.5 lw 2 lc rgb 'red' title 'poles', \
             '' using (is(w, 'zero') ? $3 : NaN):4 with points pt 6 ps 1.5 lw 2 lc rgb 'blue' title 'zeros', \
             for [k in "pole zero"] '' using (beyond(w, k) ? 0.8 * bs($3, $4) * $3 : NaN):(0.8 * bs($3, $4) * $4): \
                 (0.2 * bs($3, $4) * $3):(0.2 * bs($3, $4) * $4) with vectors head filled size screen 0.012,20 lw 1.5 \
                 lc rgb (k eq 'pole' ? 'red' : 'blue') notitle, \
             for [k in "pole zero"] '' using (beyond(w, k) ? bs($3, $4) * $3 : NaN):(bs($3, $4) * $4) \
                 with points pt (k eq 'pole' ? 2 : 6) ps 1.5 lw 2 lc rgb (k eq 'pole' ? 'red' : 'blue') notitle, \
             for [k in "pole zero"] '' using (beyond(w, k) ? (nlab = nlab + 1, 0.72 * bs($3, $4) * $3) : NaN): \
                 (0.72 * bs($3, $4) * $4 + labdir($3, $4) * (0.09 + 0.08 * (nlab - 1)) * R):(k.' '.rootval($3, $4)) \
                 with labels center tc rgb (k eq 'pole' ? 'red' : 'blue') notitle
    }
    eval(report('polezero_'.view))
    if (rangefile ne '' && view ne 'slow') {
        set print rangefile append; print sprintf('polezero_%s_beyond %d', view, value('n_beyond_'.w)); set print
    }
}
unset parametric
set key default
set key autotitle columnhead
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

# ---- §2.2: the whole curves (the pole-zero maps' ranges are not kept: x from the data, y autoscaled)
set output o('snr.png')
set autoscale xy
stats f('snr.csv') using 1 nooutput
set xrange [STATS_min:STATS_max]
set autoscale y
# the legends beside the curves, never on them; both panels on one frequency axis
set key outside right top vertical Left reverse samplen 2
set lmargin 10; set rmargin at screen 0.78
set offsets 0, 0, graph 0.04, graph 0.04
set multiplot layout 2,1 title config_name.': §2.2, nested loops against the standard single loop'
set title 'signal-to-noise ratio (eq. 8): tip per reference over tip per current disturbance {/Symbol e}'
set ylabel 'ratio [dB] (A/rad)'
plot f('snr.csv') using 1:'nested_snr_db' with lines lw 2 title 'nested (eq. 10)', \
     ''           using 1:'standard_snr_db' with lines lw 2 title 'standard, k_{c1} (eq. 12)'
eval(report('snr_ratio'))
set title 'sensitivity of the tip response to the viscous coefficient V (eq. 13)'
set ylabel '|S_{L,V}| [dB]'
plot f('snr.csv') using 1:'nested_sv_db' with lines lw 2 title 'nested (eq. 17)', \
     ''           using 1:'standard_sv_db' with lines lw 2 title 'standard (eq. 18)'
eval(report('snr_sensitivity'))
unset multiplot
set lmargin; set rmargin
set offsets 0, 0, 0, 0
set key default
set key autotitle columnhead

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
