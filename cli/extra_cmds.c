/* Registry of the subcommands beyond run/design/config-doc. */
#include "cli.h"

const fa_cli_command fa_cli_extra[] = {{"", 0}};
const size_t fa_cli_n_extra = 0;
