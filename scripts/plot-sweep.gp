# SPDX-License-Identifier: GPL-3.0-or-later
# flexarm sweep plots (gnuplot >= 5, pngcairo), from the files of `flexarm-run sweep`.
#   gnuplot -e "dir='out/two_mass_scheme1-sweep'" scripts/plot-sweep.gp
# Writes dir/scatter_K.png (every figure against the K-th varied parameter; red: a sample
# whose verdict is not ok) and dir/histograms.png (every figure; settling times that were not
# reached are counted in the title, not plotted).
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

do for [p = 1:n_params] {
    pc = value('param_col_'.p)
    set output o(sprintf('scatter_%d.png', p))
    set multiplot layout rows, cols title config_name.sprintf(': %d samples, figures against ', n_samples).value('param_label_'.p).' (red: verdict not ok)'
    set xlabel value('param_label_'.p)
    do for [k = 1:n_figs] {
        set ylabel value('fig_label_'.k)
        set title value('fig_label_'.k) enhanced
        stats csv every ::1 using (has(fv(k)) && has(column(pc))) nooutput
        if (STATS_sum > 0) {
            plot csv every ::1 using (column(pc)):(fv(k)):(okc(0)) with points pt 7 ps 0.35 lc rgb variable notitle
        } else {
            set title value('fig_label_'.k).': no sample has a value'
            plot [0:1] [0:1] NaN notitle
        }
    }
    unset multiplot
}

set output o('histograms.png')
set multiplot layout rows, cols title config_name.sprintf(': distribution of each figure over %d samples', n_samples)
set style fill solid 0.6 border -1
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
        set xrange [lo - w : hi + w]
        set title sprintf('%d samples%s', nvalid, nunset > 0 ? sprintf(', %d without a value (not reached / none)', nunset) : '')
        plot csv every ::1 using (has(fv(k)) ? w * floor((fv(k) - lo) / w) + lo + w / 2 : lo + w / 2):(has(fv(k)) ? 1.0 : 0.0) \
             smooth frequency with boxes lc rgb '#1f77b4' notitle
        set autoscale x
    } else {
        set title 'no sample has a value'
        unset xrange
        plot 0 with lines lc rgb 'gray' notitle
    }
}
unset multiplot
