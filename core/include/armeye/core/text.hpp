// Text that quotes outside input in a one-line message.
//
// Error messages name the input and the problem on one line; when they quote the input (a YAML
// key, a parser's view of a bad character, a request id) a newline or terminal escape in it
// would break that. Pure functions, thread-safe.
#pragma once

#include <string>
#include <string_view>

namespace armeye {

/// `text` with every control character written as a C escape ("\n", "\t", "\r", "\x1b", "\x7f"),
/// so that the result never spans lines. Other bytes (UTF-8 included) are kept.
std::string OneLine(std::string_view text);

}  // namespace armeye
