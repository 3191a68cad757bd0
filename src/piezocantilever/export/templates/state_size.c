/* Host-side entry point of software in the loop (not part of the port). */
#include <stddef.h>

#include "${name}.h"

size_t ${name}_shim_state_size(void)
{
    return sizeof(${name}_state);
}
