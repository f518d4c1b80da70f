// HDF5 errors as h5::Error: the error stack walked into text, HDF5's printing silenced.
#include "drivepop/analysis/io/h5.hpp"

#include <algorithm>
#include <cstdio>
#include <string>

namespace drivepop::analysis::h5 {

Error::Error(std::string operation, std::string object, std::string stack)
    : std::runtime_error(operation + " failed on '" + object + "': " + stack),
      operation_(std::move(operation)),
      object_(std::move(object)),
      stack_(std::move(stack)) {}

void silence_hdf5_errors() noexcept {
  // With a thread-safe HDF5 (Debian's is) the automatic printing is a per-thread setting.
  thread_local bool silenced = false;
  if (!silenced) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // the one call not wrapped: it is the switch
    silenced = true;
  }
}

namespace {

std::string error_message(hid_t msg_id) {
  char buf[256] = {};
  if (H5Eget_msg(msg_id, nullptr, buf, sizeof buf) < 0) return "?";
  return buf;
}

herr_t walk_error(unsigned n, const H5E_error2_t* err, void* client) {
  auto& text = *static_cast<std::string*>(client);
  char index[16];
  std::snprintf(index, sizeof index, "#%03u ", n);
  if (!text.empty()) text += "; ";
  text += index;
  text += err->func_name ? err->func_name : "?";
  text += "(): ";
  std::string desc = err->desc ? err->desc : "";
  std::erase_if(desc, [](char c) { return c == '\n' || c == '\r'; });  // ctime() in H5F_open
  text += desc;
  text += " (" + error_message(err->maj_num) + ": " + error_message(err->min_num) + ")";
  return 0;
}

}  // namespace

std::string take_error_stack() {
  // Walking the error stack must not itself go through call(): these calls report nothing.
  hid_t stack = H5Eget_current_stack();  // copies and clears the current stack
  if (stack < 0) return "(HDF5 error stack unavailable)";
  std::string text;
  H5Ewalk2(stack, H5E_WALK_DOWNWARD, walk_error, &text);
  H5Eclose_stack(stack);
  return text.empty() ? std::string("(HDF5 reported no error stack)") : text;
}

void throw_error(std::string_view operation, std::string_view object) {
  throw Error(std::string(operation), std::string(object), take_error_stack());
}

}  // namespace drivepop::analysis::h5
