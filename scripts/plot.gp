# SPDX-License-Identifier: GPL-3.0-or-later
# flexarm trace plots (gnuplot >= 5.2, pngcairo or svg).  Called by plot-trace:
#   gnuplot -c plot.gp TRACE OUTDIR TITLE EXPERIMENT N_MASSES CURRENT_LIMIT DEFL_LIMIT DESIGN_DEFL FORMAT
# Arguments arrive as strings (any path works, apostrophes included); empty limits are not drawn.
# A motor step's settling band comes as numbers before -c (plot-trace reads them from summary.ini):
#   -e "step_amp = A; settle_t = T"   the step's size [rad] and its 1 % settling time [s from t = 0]
# (absent or NaN: no band; settle_t < 0: did not settle, the band without the time).
# Writes OUTDIR/tip, error, motor, current, deflection, parts and overview .png (or .svg).
trace  = ARG1
outdir = ARG2
ttl    = ARG3
exper  = ARG4
n      = int(ARG5)
ilim   = (ARG6 eq '' ? NaN : ARG6 + 0.0)
dlim   = (ARG7 eq '' ? NaN : ARG7 + 0.0)
ddes   = (ARG8 eq '' ? NaN : ARG8 + 0.0)
fmt    = (ARG9 eq 'svg' ? 'svg' : 'png')
step   = (exper eq 'motor_step')
if (!exists("step_amp")) step_amp = NaN
if (!exists("settle_t")) settle_t = NaN
band   = step && step_amp == step_amp && step_amp != 0
bw     = 0.01 * abs(step_amp)   # the band's half-width: 1 % of the step

set datafile separator ','
set datafile columnheaders
set grid
set offsets graph 0, 0, 0.06, 0.06
set xlabel 'time [s]'
# legends beside the plot, never on the curves
set key outside right top vertical Left reverse samplen 2

# enhanced text would read _ ^ { } @ & ~ in a config name or path as markup: escape them
esc(s) = strlen(s) == 0 ? '' : (strstrt('_^{}@&~\', s[1:1]) > 0 ? '\'.s[1:1] : s[1:1]).esc(s[2:*])
ttl = esc(ttl)

# the unit of an angle panel from the data: mrad below 1 rad, else rad
uscale(m) = (m < 1.0 ? 1000.0 : 1.0)
uname(m) = (m < 1.0 ? 'mrad' : 'rad')
col(i) = sprintf('theta_%d_rad', i)

# the largest |value| of each panel's curves
set terminal push
set terminal unknown

# stats of one column into S_max_abs
m_angles = 0.0
do for [c in 'theta_ref_rad theta_nr_rad theta_mr_rad theta_m_rad tip_rad'] {
    stats trace using (abs(column(c))) nooutput name 'S'
    if (S_max > m_angles) { m_angles = S_max }
}
do for [i = 1:n] {
    stats trace using (abs(column(col(i)))) nooutput name 'S'
    if (S_max > m_angles) { m_angles = S_max }
}
if (step) {
    stats trace using (abs(column('theta_mr_rad') - column('theta_m_rad'))) nooutput name 'S'
    m_err = S_max
} else {
    stats trace using (abs(column('tip_rad') - column('theta_nr_rad'))) nooutput name 'S'
    m_err = S_max
    stats trace using (abs(column('tip_rad') - column('theta_ref_rad'))) nooutput name 'S'
    if (S_max > m_err) { m_err = S_max }
}
# the step's target: the reference at the end of the run (the band is around it)
target = NaN
if (band) {
    stats trace using 0 nooutput name 'N'
    stats trace using (column(0) == N_max ? column('theta_mr_rad') : NaN) nooutput name 'L'
    target = L_max
}
stats trace using (abs(column('deflection_rad'))) nooutput name 'S'
m_defl = S_max
if (dlim == dlim && dlim > m_defl) { m_defl = dlim }
if (ddes == ddes && ddes > m_defl) { m_defl = ddes }
stats trace using (abs(column('feedforward_rad'))) nooutput name 'S'
m_parts = S_max
stats trace using (abs(column('feedback_rad'))) nooutput name 'S'
if (S_max > m_parts) { m_parts = S_max }
set terminal pop

sa = uscale(m_angles); ua = uname(m_angles)
se = uscale(m_err);    ue = uname(m_err)
sd = uscale(m_defl);   ud = uname(m_defl)
sp = uscale(m_parts);  up = uname(m_parts)
lim_txt(x, s, u) = sprintf('%.4g %s', s * x, u)
# the settling band's legend, and the settling time marked on the time axis
band_txt = band ? '±1 % of the step'.(settle_t < 0 ? ': not settled' : '') : ''
settle_mark = band && settle_t >= 0
settle_txt = settle_mark ? sprintf('1 %% settled, t = %.3g s', settle_t) : ''

if (fmt eq 'svg') {
    set terminal svg size 1000,560 enhanced font 'sans,11' background '#ffffff'
} else {
    set terminal pngcairo size 1000,560 enhanced font 'sans,10'
}
ext = '.'.fmt

# ---- the panels, each a macro-free block used by the single plots and the overview ----
# tip: desired, achievable reference and every mass (motor_step: the masses, tip clamped)
set output outdir.'/tip'.ext
set title ttl.(step ? ': motor and masses (tip clamped)' : ': tip position')
set ylabel 'angle ['.ua.']'
if (step) {
    plot trace using 't_s':(sa * column('theta_m_rad')) with lines lw 2 lc rgb '#d62728' title 'motor θ_m', \
         for [i = 1:n] '' using 't_s':(sa * column(col(i))) with lines lw (i == n ? 2 : 1) \
         title (i == n ? sprintf('tip θ_%d (clamped)', i) : sprintf('mass %d θ_%d', i, i))
} else {
    plot trace using 't_s':(sa * column('theta_ref_rad')) with lines lw 2 dt 2 lc rgb '#555555' title 'desired P_p', \
         ''    using 't_s':(sa * column('theta_nr_rad')) with lines lw 1 lc rgb '#1f77b4' title 'reference θ_{nr}', \
         for [i = 1:n - 1] '' using 't_s':(sa * column(col(i))) with lines lw 1 dt 4 title sprintf('mass %d θ_%d', i, i), \
         ''    using 't_s':(sa * column('tip_rad')) with lines lw 2 lc rgb '#d62728' title sprintf('tip θ_%d', n)
}

# tracking error on its own scale
set output outdir.'/error'.ext
set title ttl.(step ? ': motor error' : ': tracking error')
set ylabel 'error ['.ue.']'
if (step) {
    if (settle_mark) { set arrow 1 from settle_t, graph 0 to settle_t, graph 1 nohead dt 2 lw 1 lc rgb '#2ca02c' }
    plot trace using 't_s':(band ? -se * bw : NaN):(se * bw) with filledcurves \
               fs transparent solid 0.25 noborder lc rgb '#2ca02c' title band_txt, \
         NaN with lines dt 2 lw 1 lc rgb '#2ca02c' title settle_txt, \
         ''    using 't_s':(se * (column('theta_m_rad') - column('theta_mr_rad'))) with lines lw 2 lc rgb '#d62728' title 'θ_m − θ_{mr}'
    unset arrow 1
} else {
    plot trace using 't_s':(se * (column('tip_rad') - column('theta_nr_rad'))) with lines lw 2 lc rgb '#d62728' title 'tip − θ_{nr}', \
         ''    using 't_s':(se * (column('tip_rad') - column('theta_ref_rad'))) with lines lw 1 lc rgb '#555555' title 'tip − desired P_p'
}

# motor angle and its reference
set output outdir.'/motor'.ext
set title ttl.': motor angle'
set ylabel 'angle ['.ua.']'
if (step) {
    if (settle_mark) { set arrow 1 from settle_t, graph 0 to settle_t, graph 1 nohead dt 2 lw 1 lc rgb '#2ca02c' }
    plot trace using 't_s':(band ? sa * (target - bw) : NaN):(sa * (target + bw)) with filledcurves \
               fs transparent solid 0.25 noborder lc rgb '#2ca02c' title band_txt, \
         NaN with lines dt 2 lw 1 lc rgb '#2ca02c' title settle_txt, \
         ''    using 't_s':(sa * column('theta_mr_rad')) with steps lw 1 lc rgb '#1f77b4' title 'reference θ_{mr}', \
         ''    using 't_s':(sa * column('theta_m_rad')) with lines lw 2 lc rgb '#d62728' title 'motor θ_m'
    unset arrow 1
} else {
    plot trace using 't_s':(sa * column('theta_mr_rad')) with steps lw 1 lc rgb '#1f77b4' title 'reference θ_{mr}', \
         ''    using 't_s':(sa * column('theta_m_rad')) with lines lw 2 lc rgb '#d62728' title 'motor θ_m', \
         ''    using 't_s':(sa * column('tip_rad')) with lines lw 1 lc rgb '#555555' title 'tip θ_n'
}

# current with the amplifier limit
set output outdir.'/current'.ext
set title ttl.': motor current'
set ylabel 'current [A]'
plot trace using 't_s':'current_cmd_A' with steps lw 1 lc rgb '#1f77b4' title 'commanded', \
     ''    using 't_s':'current_A' with steps lw 2 lc rgb '#d62728' title 'applied (saturated)', \
     ''    using 't_s':'i_comp_A' with steps lw 1 lc rgb '#2ca02c' title 'compensation i_c', \
     (ilim == ilim ? ilim : NaN) with lines dt 3 lw 1.5 lc rgb '#000000' title (ilim == ilim ? sprintf('±current limit %.3g A', ilim) : ''), \
     (ilim == ilim ? -ilim : NaN) with lines dt 3 lw 1.5 lc rgb '#000000' notitle

# deflection with the beam's limit and the design's prediction
set output outdir.'/deflection'.ext
set title ttl.': deflection θ_m − θ_n'
set ylabel 'deflection ['.ud.']'
plot trace using 't_s':(sd * column('deflection_rad')) with lines lw 2 lc rgb '#d62728' title 'θ_m − θ_n', \
     (dlim == dlim ? sd * dlim : NaN) with lines dt 3 lw 1.5 lc rgb '#000000' title (dlim == dlim ? '±beam limit '.lim_txt(dlim, sd, ud) : ''), \
     (dlim == dlim ? -sd * dlim : NaN) with lines dt 3 lw 1.5 lc rgb '#000000' notitle, \
     (ddes == ddes ? sd * ddes : NaN) with lines dt 2 lw 1 lc rgb '#1f77b4' title (ddes == ddes ? '±design deflection '.lim_txt(ddes, sd, ud) : ''), \
     (ddes == ddes ? -sd * ddes : NaN) with lines dt 2 lw 1 lc rgb '#1f77b4' notitle

# what the outer loop commands: feedforward and feedback parts of θmr
set output outdir.'/parts'.ext
if (step) {
    set title ttl.': inner loop, commanded current and its compensation part i_c'
    set ylabel 'current [A]'
    plot trace using 't_s':'current_cmd_A' with steps lw 1 lc rgb '#1f77b4' title 'commanded', \
         ''    using 't_s':'i_comp_A' with steps lw 2 lc rgb '#2ca02c' title 'compensation i_c'
} else {
    set title ttl.': outer loop output θ_{mr} = feedforward + feedback'
    set ylabel 'angle ['.up.']'
    plot trace using 't_s':(sp * column('feedforward_rad')) with lines lw 2 lc rgb '#1f77b4' title 'feedforward', \
         ''    using 't_s':(sp * column('feedback_rad')) with lines lw 2 lc rgb '#d62728' title 'feedback'
}

# overview: the six panels on one page
unset output
if (fmt eq 'svg') {
    set terminal svg size 1100,1150 enhanced font 'sans,10' background '#ffffff'
} else {
    set terminal pngcairo size 1100,1150 enhanced font 'sans,9'
}
set output outdir.'/overview'.ext
set multiplot layout 3,2 title ttl.'   (time axes in s)'
set key below horizontal samplen 2
unset xlabel
set title (step ? 'motor and masses (tip clamped)' : 'tip')
set ylabel ua
if (step) {
    plot trace using 't_s':(sa * column('theta_m_rad')) with lines lw 2 lc rgb '#d62728' title 'θ_m', \
         for [i = 1:n] '' using 't_s':(sa * column(col(i))) with lines lw (i == n ? 2 : 1) \
         title (i == n ? 'tip (clamped)' : sprintf('θ_%d', i))
} else {
    plot trace using 't_s':(sa * column('theta_ref_rad')) with lines lw 2 dt 2 lc rgb '#555555' title 'desired', \
         ''    using 't_s':(sa * column('theta_nr_rad')) with lines lw 1 lc rgb '#1f77b4' title 'θ_{nr}', \
         for [i = 1:n - 1] '' using 't_s':(sa * column(col(i))) with lines lw 1 dt 4 title sprintf('θ_%d', i), \
         ''    using 't_s':(sa * column('tip_rad')) with lines lw 2 lc rgb '#d62728' title 'tip'
}
set title (step ? 'motor error' : 'tracking error')
set ylabel ue
if (step) {
    if (settle_mark) { set arrow 1 from settle_t, graph 0 to settle_t, graph 1 nohead dt 2 lw 1 lc rgb '#2ca02c' }
    plot trace using 't_s':(band ? -se * bw : NaN):(se * bw) with filledcurves \
               fs transparent solid 0.25 noborder lc rgb '#2ca02c' title (band ? '±1 % band' : ''), \
         ''    using 't_s':(se * (column('theta_m_rad') - column('theta_mr_rad'))) with lines lw 2 lc rgb '#d62728' title 'θ_m − θ_{mr}'
    unset arrow 1
} else {
    plot trace using 't_s':(se * (column('tip_rad') - column('theta_nr_rad'))) with lines lw 2 lc rgb '#d62728' title 'tip − θ_{nr}', \
         ''    using 't_s':(se * (column('tip_rad') - column('theta_ref_rad'))) with lines lw 1 lc rgb '#555555' title 'tip − desired'
}
set title 'motor'
set ylabel ua
if (settle_mark) { set arrow 1 from settle_t, graph 0 to settle_t, graph 1 nohead dt 2 lw 1 lc rgb '#2ca02c' }
plot trace using 't_s':(band ? sa * (target - bw) : NaN):(sa * (target + bw)) with filledcurves \
           fs transparent solid 0.25 noborder lc rgb '#2ca02c' title (band ? '±1 % band' : ''), \
     ''    using 't_s':(sa * column('theta_mr_rad')) with steps lw 1 lc rgb '#1f77b4' title 'θ_{mr}', \
     ''    using 't_s':(sa * column('theta_m_rad')) with lines lw 2 lc rgb '#d62728' title 'θ_m'
unset arrow 1
set title 'current'
set ylabel 'A'
plot trace using 't_s':'current_A' with steps lw 2 lc rgb '#d62728' title 'applied', \
     (ilim == ilim ? ilim : NaN) with lines dt 3 lw 1.5 lc rgb '#000000' title (ilim == ilim ? '±limit' : ''), \
     (ilim == ilim ? -ilim : NaN) with lines dt 3 lw 1.5 lc rgb '#000000' notitle
set title 'deflection θ_m − θ_n'
set ylabel ud
plot trace using 't_s':(sd * column('deflection_rad')) with lines lw 2 lc rgb '#d62728' title 'θ_m − θ_n', \
     (dlim == dlim ? sd * dlim : NaN) with lines dt 3 lw 1.5 lc rgb '#000000' title (dlim == dlim ? '±beam limit' : ''), \
     (dlim == dlim ? -sd * dlim : NaN) with lines dt 3 lw 1.5 lc rgb '#000000' notitle, \
     (ddes == ddes ? sd * ddes : NaN) with lines dt 2 lw 1 lc rgb '#1f77b4' title (ddes == ddes ? '±design' : ''), \
     (ddes == ddes ? -sd * ddes : NaN) with lines dt 2 lw 1 lc rgb '#1f77b4' notitle
if (step) {
    set title 'compensation i_c'
    set ylabel 'A'
    plot trace using 't_s':'current_cmd_A' with steps lw 1 lc rgb '#1f77b4' title 'commanded', \
         ''    using 't_s':'i_comp_A' with steps lw 2 lc rgb '#2ca02c' title 'i_c'
} else {
    set title 'θ_{mr} parts'
    set ylabel up
    plot trace using 't_s':(sp * column('feedforward_rad')) with lines lw 2 lc rgb '#1f77b4' title 'feedforward', \
         ''    using 't_s':(sp * column('feedback_rad')) with lines lw 2 lc rgb '#d62728' title 'feedback'
}
unset multiplot
unset output
