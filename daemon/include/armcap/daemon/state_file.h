// Files of the state folder written whole or not at all.
#pragma once

#include <string>

namespace armcap::daemon {

/// Writes text to path through a temporary file beside it (created with `mode` from its first
/// byte, flushed to the disk) renamed over it, so that a reader, or the next start after a
/// crash or power loss, never sees half a file. Throws std::runtime_error "<path>: cannot
/// write the <what>: <reason>"; the temporary file is removed then.
void writeFileAtomically(const std::string& path, const std::string& text, const std::string& what,
                         unsigned mode = 0644);

}  // namespace armcap::daemon
