/* Registry of the subcommands beyond run/design/config-doc. */
#include "cli.h"

int fa_cli_virtual_rig(int argc, char **argv);

const fa_cli_command fa_cli_extra[] = {{"rig", fa_cli_rig}, {"virtual-rig", fa_cli_virtual_rig}};
const size_t fa_cli_n_extra = sizeof fa_cli_extra / sizeof fa_cli_extra[0];
