# SPDX-License-Identifier: GPL-3.0-or-later
# flexarm sweep plots (gnuplot >= 5, pngcairo), from the files of `flexarm-run sweep`.
#   gnuplot -e "dir='out/two_mass_scheme1-sweep'" scripts/plot-sweep.gp
# Writes dir/scatter_K.png (every figure against the K-th varied parameter; red: a sample
# whose verdict is not ok) and dir/histograms.png (every figure; settling times that were not
# reached are counted in the title, not plotted). Both draw the limits beside their figures:
# the beam's deflection limit, the current limit and the settling goal (the check time: the end
# of the move plus the settling allowance) as the samples' summaries state them (lim_* in
# sweep_labels.gp; two lines when a --vary moves the limit: its smallest and largest value), and
# the verdicts' thresholds (saturated from 20 % of the move at the limit, unstable above an
# envelope growth of 1.5; docs/model.md), as sweep_labels.gp gives them from src/run/verdict.h.
# rangefile='FILE' (optional): each panel's y range (x for a histogram) and its limit, appended.
# part='P', parts='N' (optional): draw only the plots P, P + N, ... of scatter_1 ... scatter_K,
# histograms (counted from 0), so that N gnuplots share them (flexarm-run sweep --jobs N).
if (!exists("dir")) dir = '.'
if (!exists("outdir")) outdir = dir   # where the PNGs go (flexarm-run: a private directory, renamed from)
load dir.'/sweep_labels.gp'    # config_name, n_params, n_figs, the columns and their labels

set datafile separator ','
set grid
set terminal pngcairo size 1500,1150 enhanced font 'sans,9'
f(n) = dir.'/'.n
o(n) = outdir.'/'.n
csv = f('sweep.csv')
cols = n_figs <= 4 ? 2 : 3
rows = int((n_figs + cols - 1) / cols)
# a figure's value, NaN for "not reached" (-1) where that is what -1 means
fv(k) = (value('fig_unset_'.k) && column(value('fig_col_'.k)) == -1) ? NaN : column(value('fig_col_'.k))
# a row without the figure adds 0 to the first bin: a NaN would split smooth frequency's sums
has(x) = x == x ? 1 : 0
okc(dummy) = strcol(status_col) eq 'ok' ? 0x1f77b4 : 0xd62728
if (!exists("rangefile")) rangefile = ''
part = exists("part") ? part + 0 : 0
parts = exists("parts") ? parts + 0 : 1

# the limit drawn beside figure k: the summary's key, its text, and a verdict threshold
limkey(n) = n eq 'max_deflection_rad' ? 'deflection_limit_rad' : n eq 'peak_current_A' ? 'current_limit_A' : \
    (n eq 'tip_settling_time_2pct_s' || n eq 'tip_settling_time_5pct_s') ? 'tip_error_check_time_s' : ''
limtxt(n) = n eq 'max_deflection_rad' ? 'beam limit' : n eq 'peak_current_A' ? 'current limit' : 'settling goal (check time)'
if (!exists("verdict_saturation_share_pct")) verdict_saturation_share_pct = NaN
if (!exists("verdict_envelope_growth")) verdict_envelope_growth = NaN
thr(n) = n eq 'saturation_share_pct' ? verdict_saturation_share_pct : n eq 'envelope_growth' ? verdict_envelope_growth : NaN
thrtxt(n) = n eq 'saturation_share_pct' ? sprintf('saturated from %g %%', verdict_saturation_share_pct) : \
    sprintf('unstable above %g', verdict_envelope_growth)
# into llo, lhi, ltxt (llo NaN: none)
limits(k) = sprintf("nm = value('fig_name_%d'); lk = limkey(nm); ln = lk ne '' && exists('lim_'.lk.'_n') ? value('lim_'.lk.'_n') : 0; " . \
    "llo = ln > 0 ? value('lim_'.lk.'_lo') : thr(nm); lhi = ln > 0 ? value('lim_'.lk.'_hi') : llo; " . \
    "ltxt = ln > 0 ? (llo == lhi ? sprintf('%%s %%.4g', limtxt(nm), llo) : sprintf('%%s %%.4g to %%.4g (by sample)', limtxt(nm), llo, lhi)) : " . \
    "(llo == llo ? thrtxt(nm) : '')", k)
set key top right samplen 1.5 font ',8'

set offsets graph 0.03, graph 0.03, 0, 0   # no sample on the border
do for [p = 1:n_params] {
    if ((p - 1) % parts != part) { continue }
    pc = value('param_col_'.p)
    set output o(sprintf('scatter_%d.png', p))
    set multiplot layout rows, cols title config_name.sprintf(': %d samples, figures against ', n_samples).value('param_label_'.p).' (red: verdict not ok)'
    set xlabel value('param_label_'.p)
    do for [k = 1:n_figs] {
        set ylabel value('fig_label_'.k)
        set title value('fig_label_'.k) enhanced
        stats csv every ::1 using (has(fv(k)) && has(column(pc))) nooutput
        eval(limits(k))
        if (STATS_sum > 0) {
            # the y range: every value and the limit, a margin, room above for the legend
            stats csv every ::1 using (has(column(pc)) ? fv(k) : NaN) nooutput
            ylo = STATS_min; yhi = STATS_max
            if (llo == llo) { ylo = llo < ylo ? llo : ylo; yhi = lhi > yhi ? lhi : yhi }
            dy = yhi > ylo ? yhi - ylo : (abs(yhi) > 0 ? 0.02 * abs(yhi) : 1e-6)
            set yrange [ylo - 0.05 * dy : yhi + 0.2 * dy]
            unset arrow
            if (llo == llo) { set arrow 1 from graph 0, first llo to graph 1, first llo nohead dt 2 lw 1.5 lc rgb '#000000' }
            if (llo == llo && lhi != llo) { set arrow 2 from graph 0, first lhi to graph 1, first lhi nohead dt 2 lw 1.5 lc rgb '#000000' }
            plot csv every ::1 using (column(pc)):(fv(k)):(okc(0)) with points pt 7 ps 0.35 lc rgb variable notitle, \
                 NaN with lines dt 2 lw 1.5 lc rgb '#000000' title ltxt
            unset arrow
            set autoscale y
            if (rangefile ne '') { set print rangefile append; \
                print sprintf('scatter_%d %s y %.6g %.6g limit %.6g %.6g', p, nm, GPVAL_Y_MIN, GPVAL_Y_MAX, llo, lhi); set print }
        } else {
            set title value('fig_label_'.k).': no sample has a value'
            plot [0:1] [0:1] NaN notitle
        }
    }
    unset multiplot
}

if (n_params % parts != part) { exit }
set output o('histograms.png')
set multiplot layout rows, cols title config_name.sprintf(': distribution of each figure over %d samples', n_samples)
set style fill solid 0.6 border -1
set offsets 0, 0, graph 0.2, 0   # room above the bars for the legend
set ylabel 'samples'
do for [k = 1:n_figs] {
    set xlabel value('fig_label_'.k)
    stats csv every ::1 using (has(fv(k))) nooutput
    nvalid = STATS_sum
    nunset = STATS_records - STATS_sum
    if (nvalid > 0) {
        stats csv every ::1 using (fv(k)) nooutput
        lo = STATS_min; hi = STATS_max
        w = (hi - lo) / 30.0
        if (w <= 0) { w = (abs(hi) > 0 ? abs(hi) * 0.01 : 1e-6); lo = lo - 15 * w; hi = hi + 15 * w }
        set boxwidth 0.9 * w absolute
        # the limit within the view too (the bins stay those of the values)
        eval(limits(k))
        xlo = lo - w; xhi = hi + w
        if (llo == llo && (llo < xlo || lhi > xhi)) {
            xlo = llo < xlo ? llo : xlo; xhi = lhi > xhi ? lhi : xhi
            xlo = xlo - 0.04 * (xhi - xlo); xhi = xhi + 0.04 * (xhi - xlo)
        }
        set xrange [xlo : xhi]
        unset arrow
        if (llo == llo) { set arrow 1 from llo, graph 0 to llo, graph 1 nohead dt 2 lw 1.5 lc rgb '#000000' front }
        if (llo == llo && lhi != llo) { set arrow 2 from lhi, graph 0 to lhi, graph 1 nohead dt 2 lw 1.5 lc rgb '#000000' front }
        set title sprintf('%d samples%s', nvalid, nunset > 0 ? sprintf(', %d without a value (not reached / none)', nunset) : '')
        plot csv every ::1 using (has(fv(k)) ? w * floor((fv(k) - lo) / w) + lo + w / 2 : lo + w / 2):(has(fv(k)) ? 1.0 : 0.0) \
             smooth frequency with boxes lc rgb '#1f77b4' notitle, \
             NaN with lines dt 2 lw 1.5 lc rgb '#000000' title ltxt
        if (rangefile ne '') { set print rangefile append; \
            print sprintf('histogram %s x %.6g %.6g limit %.6g %.6g', nm, GPVAL_X_MIN, GPVAL_X_MAX, llo, lhi); set print }
        unset arrow
        set autoscale x
    } else {
        set title 'no sample has a value'
        unset xrange
        plot [0:1] [0:1] NaN notitle   # (a constant would be an empty y range)
    }
}
unset multiplot
