// Attributes of an object (a group or a dataset): scalars, strings, int64 arrays.
#include "drivepop/analysis/io/h5.hpp"

#include <string>
#include <vector>

#include "h5_internal.hpp"

namespace drivepop::analysis::h5 {

std::string Object::where() const {
  return file_ + ":" + path_;
}

std::string Object::child_path(std::string_view name) const {
  if (!name.empty() && name.front() == '/') return std::string(name);
  if (path_ == "/") return "/" + std::string(name);
  return path_ + "/" + std::string(name);
}

bool Object::has_attribute(std::string_view name) const {
  const std::string n(name);
  return call("H5Aexists", where() + "@" + n, H5Aexists, id(), n.c_str()) > 0;
}

namespace {

AttributeHandle recreate_attribute(const Object& obj, const std::string& name, hid_t type,
                                   hid_t space, const std::string& what) {
  if (obj.has_attribute(name)) call("H5Adelete", what, H5Adelete, obj.id(), name.c_str());
  return AttributeHandle(call("H5Acreate2", what, H5Acreate2, obj.id(), name.c_str(), type, space,
                              H5P_DEFAULT, H5P_DEFAULT));
}

}  // namespace

template <AttributeValue T>
void Object::set_attribute(std::string_view name, T value) {
  const std::string n(name);
  const std::string what = where() + "@" + n;
  Dataspace space = Dataspace::scalar();
  AttributeHandle attr = recreate_attribute(*this, n, file_type<T>(), space.id(), what);
  call("H5Awrite", what, H5Awrite, attr.get(), mem_type<T>(), static_cast<const void*>(&value));
}

void Object::set_attribute(std::string_view name, std::string_view value) {
  const std::string n(name);
  const std::string what = where() + "@" + n;
  const std::string v(value);
  DatatypeHandle type = vlen_string_type(what);
  Dataspace space = Dataspace::scalar();
  AttributeHandle attr = recreate_attribute(*this, n, type.get(), space.id(), what);
  const char* p = v.c_str();
  call("H5Awrite", what, H5Awrite, attr.get(), type.get(), static_cast<const void*>(&p));
}

template <AttributeValue T>
T Object::attribute(std::string_view name) const {
  const std::string n(name);
  const std::string what = where() + "@" + n;
  AttributeHandle attr(call("H5Aopen", what, H5Aopen, id(), n.c_str(), H5P_DEFAULT));
  DataspaceHandle space(call("H5Aget_space", what, H5Aget_space, attr.get()));
  if (call("H5Sget_simple_extent_npoints", what, H5Sget_simple_extent_npoints, space.get()) != 1)
    throw Error("read attribute", what, "the attribute is not a single value");
  T value{};
  call("H5Aread", what, H5Aread, attr.get(), mem_type<T>(), static_cast<void*>(&value));
  return value;
}

std::string Object::string_attribute(std::string_view name) const {
  const std::string n(name);
  const std::string what = where() + "@" + n;
  AttributeHandle attr(call("H5Aopen", what, H5Aopen, id(), n.c_str(), H5P_DEFAULT));
  DatatypeHandle type(call("H5Aget_type", what, H5Aget_type, attr.get()));
  DataspaceHandle space(call("H5Aget_space", what, H5Aget_space, attr.get()));
  const auto npoints =
      call("H5Sget_simple_extent_npoints", what, H5Sget_simple_extent_npoints, space.get());
  if (npoints != 1) throw Error("read attribute", what, "the attribute is not a single string");
  auto values = read_string_elements(type.get(), space.get(), 1, what, [&](hid_t mem, void* buf) {
    call("H5Aread", what, H5Aread, attr.get(), mem, buf);
  });
  return values.front();
}

std::vector<std::string> Object::attribute_names() const {
  std::vector<std::string> names;
  auto collect = [](hid_t, const char* name, const H5A_info_t*, void* data) -> herr_t {
    static_cast<std::vector<std::string>*>(data)->emplace_back(name);
    return 0;
  };
  call("H5Aiterate2", where(), H5Aiterate2, id(), H5_INDEX_NAME, H5_ITER_INC, nullptr, +collect,
       static_cast<void*>(&names));
  return names;
}

std::string Object::units() const {
  return has_attribute("units") ? string_attribute("units") : std::string();
}

void Object::set_attribute(std::string_view name, std::span<const std::int64_t> values) {
  const std::string n(name);
  const std::string what = where() + "@" + n;
  Dataspace space = Dataspace::simple({values.size()});
  AttributeHandle attr = recreate_attribute(*this, n, file_type<std::int64_t>(), space.id(), what);
  if (!values.empty())
    call("H5Awrite", what, H5Awrite, attr.get(), mem_type<std::int64_t>(),
         static_cast<const void*>(values.data()));
}

std::vector<std::int64_t> Object::int_array_attribute(std::string_view name) const {
  const std::string n(name);
  const std::string what = where() + "@" + n;
  AttributeHandle attr(call("H5Aopen", what, H5Aopen, id(), n.c_str(), H5P_DEFAULT));
  DataspaceHandle space(call("H5Aget_space", what, H5Aget_space, attr.get()));
  std::vector<std::int64_t> values(static_cast<std::size_t>(
      call("H5Sget_simple_extent_npoints", what, H5Sget_simple_extent_npoints, space.get())));
  if (!values.empty())
    call("H5Aread", what, H5Aread, attr.get(), mem_type<std::int64_t>(),
         static_cast<void*>(values.data()));
  return values;
}

template void Object::set_attribute<double>(std::string_view, double);
template void Object::set_attribute<std::int64_t>(std::string_view, std::int64_t);
template void Object::set_attribute<std::uint64_t>(std::string_view, std::uint64_t);
template double Object::attribute<double>(std::string_view) const;
template std::int64_t Object::attribute<std::int64_t>(std::string_view) const;
template std::uint64_t Object::attribute<std::uint64_t>(std::string_view) const;

}  // namespace drivepop::analysis::h5
