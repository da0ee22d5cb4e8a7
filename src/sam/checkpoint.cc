#include "sam/checkpoint.h"

#include <caffe2/serialize/inline_container.h>

#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "core/atomic_file.h"

namespace crackscan::sam {

namespace {

using Kind = PickleValue::Kind;

std::string hexByte(uint8_t b) {
  char buf[8];
  std::snprintf(buf, sizeof(buf), "0x%02x", b);
  return buf;
}

std::string shapeStr(c10::IntArrayRef s) {
  std::string out = "[";
  for (size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + "]";
}

// Storage class name (torch.<Name>) -> dtype.
bool storageDtype(const std::string& name, torch::ScalarType& dtype) {
  static const std::map<std::string, torch::ScalarType> m = {
      {"FloatStorage", torch::kFloat32}, {"HalfStorage", torch::kFloat16},
      {"BFloat16Storage", torch::kBFloat16}, {"DoubleStorage", torch::kFloat64},
      {"LongStorage", torch::kInt64},   {"IntStorage", torch::kInt32},
      {"ShortStorage", torch::kInt16},  {"CharStorage", torch::kInt8},
      {"ByteStorage", torch::kUInt8},   {"BoolStorage", torch::kBool}};
  const auto it = m.find(name);
  if (it == m.end()) return false;
  dtype = it->second;
  return true;
}

class Unpickler {
 public:
  Unpickler(const std::string& data, const PersistentLoader& pl, const std::string& what)
      : d_(data), pl_(pl), what_(what) {}

  PickleRef run() {
    while (pos_ < d_.size()) {
      const size_t at = pos_;
      const uint8_t code = u8();
      switch (code) {
        case 0x80: u8(); break;                 // PROTO
        case op::FRAME: bytes(8); break;        // FRAME: framing is transparent here
        case op::EMPTY_DICT: push(PickleValue::make(Kind::Dict)); break;
        case op::EMPTY_LIST: push(PickleValue::make(Kind::List)); break;
        case op::EMPTY_TUPLE: push(PickleValue::make(Kind::Tuple)); break;
        case op::MARK: marks_.push_back(stack_.size()); break;
        case 'X': pushString(bytes(le(4))); break;            // BINUNICODE
        case 0x8c: pushString(bytes(u8())); break;            // SHORT_BINUNICODE
        case 0x8d: pushString(bytes(le(8))); break;           // BINUNICODE8
        case 'B': pushString(bytes(le(4))); break;            // BINBYTES
        case 'C': pushString(bytes(u8())); break;             // SHORT_BINBYTES
        case 'c': {                                           // GLOBAL "module\nname\n"
          const std::string module = line(), name = line();
          pushGlobal(module, name);
          break;
        }
        case op::STACK_GLOBAL: {
          const PickleRef name = pop(at), module = pop(at);
          if (name->kind != Kind::String || module->kind != Kind::String) fail(at, "STACK_GLOBAL needs two strings");
          pushGlobal(module->s, name->s);
          break;
        }
        case 'q': memo_[u8()] = top(at); break;               // BINPUT
        case 'r': memo_[static_cast<uint32_t>(le(4))] = top(at); break;  // LONG_BINPUT
        case op::MEMOIZE: memo_[static_cast<uint32_t>(memo_.size())] = top(at); break;
        case 'h': push(memoGet(u8(), at)); break;             // BINGET
        case 'j': push(memoGet(static_cast<uint32_t>(le(4)), at)); break;  // LONG_BINGET
        case 'J': pushInt(static_cast<int32_t>(static_cast<uint32_t>(le(4)))); break;  // BININT
        case 'K': pushInt(u8()); break;                       // BININT1
        case 'M': pushInt(static_cast<int64_t>(le(2))); break;  // BININT2
        case 0x8a: {                                          // LONG1: n bytes, two's complement
          const size_t n = u8();
          if (n > 8) fail(at, "LONG1 of " + std::to_string(n) + " bytes does not fit int64");
          uint64_t v = n ? le(n) : 0;
          if (n > 0 && n < 8 && (v >> (8 * n - 1)) & 1u) v |= ~uint64_t(0) << (8 * n);
          pushInt(static_cast<int64_t>(v));
          break;
        }
        case 'G': {                                           // BINFLOAT: big-endian double
          const std::string b = bytes(8);
          uint64_t bits = 0;
          for (int k = 0; k < 8; ++k) bits = (bits << 8) | static_cast<uint8_t>(b[k]);
          double v;
          std::memcpy(&v, &bits, 8);
          auto r = PickleValue::make(Kind::Float);
          r->f = v;
          push(r);
          break;
        }
        case op::TUPLE: {
          auto t = PickleValue::make(Kind::Tuple);
          t->items = popToMark(at);
          push(t);
          break;
        }
        case op::TUPLE1: case op::TUPLE2: case op::TUPLE3: {
          const size_t n = code - op::TUPLE1 + 1;
          auto t = PickleValue::make(Kind::Tuple);
          t->items.resize(n);
          for (size_t k = n; k-- > 0;) t->items[k] = pop(at);
          push(t);
          break;
        }
        case op::NEWTRUE: case op::NEWFALSE: {
          auto r = PickleValue::make(Kind::Bool);
          r->b = code == op::NEWTRUE;
          push(r);
          break;
        }
        case 'N': push(PickleValue::make(Kind::None)); break;
        case op::BINPERSID: {
          const PickleRef pid = pop(at);
          if (!pl_) fail(at, "persistent id without a loader");
          push(pl_(pid));
          break;
        }
        case op::REDUCE: {
          const PickleRef args = pop(at), fn = pop(at);
          push(reduce(fn, args, at));
          break;
        }
        case op::BUILD: pop(at); top(at); break;  // state (OrderedDict._metadata etc.) not needed
        case op::SETITEM: {
          const PickleRef v = pop(at), k = pop(at);
          dictAt(top(at), at)->dict.emplace_back(k, v);
          break;
        }
        case op::SETITEMS: {
          auto items = popToMark(at);
          if (items.size() % 2) fail(at, "SETITEMS with an odd number of items");
          auto d = dictAt(top(at), at);
          for (size_t k = 0; k < items.size(); k += 2) d->dict.emplace_back(items[k], items[k + 1]);
          break;
        }
        case op::APPEND: {
          const PickleRef v = pop(at);
          listAt(top(at), at)->items.push_back(v);
          break;
        }
        case op::APPENDS: {
          auto items = popToMark(at);
          auto l = listAt(top(at), at);
          l->items.insert(l->items.end(), items.begin(), items.end());
          break;
        }
        case op::STOP: return pop(at);
        default: {
          std::string printable;
          if (code >= 0x20 && code < 0x7f) printable = std::string(" ('") + static_cast<char>(code) + "')";
          fail(at, "unsupported pickle opcode " + hexByte(code) + printable);
        }
      }
    }
    throw std::runtime_error(what_ + ": pickle ends without STOP");
  }

 private:
  [[noreturn]] void fail(size_t at, const std::string& msg) const {
    throw std::runtime_error(what_ + ": " + msg + " at offset " + std::to_string(at));
  }
  uint8_t u8() {
    if (pos_ >= d_.size()) fail(pos_, "truncated pickle");
    return static_cast<uint8_t>(d_[pos_++]);
  }
  uint64_t le(size_t n) {
    if (pos_ + n > d_.size()) fail(pos_, "truncated pickle");
    uint64_t v = 0;
    for (size_t k = 0; k < n; ++k) v |= uint64_t(static_cast<uint8_t>(d_[pos_ + k])) << (8 * k);
    pos_ += n;
    return v;
  }
  std::string bytes(uint64_t n) {
    if (pos_ + n > d_.size()) fail(pos_, "truncated pickle");
    std::string s = d_.substr(pos_, n);
    pos_ += n;
    return s;
  }
  std::string line() {
    const size_t e = d_.find('\n', pos_);
    if (e == std::string::npos) fail(pos_, "GLOBAL without newline");
    std::string s = d_.substr(pos_, e - pos_);
    pos_ = e + 1;
    return s;
  }
  void push(PickleRef v) { stack_.push_back(std::move(v)); }
  void pushString(std::string s) {
    auto r = PickleValue::make(Kind::String);
    r->s = std::move(s);
    push(r);
  }
  void pushInt(int64_t v) {
    auto r = PickleValue::make(Kind::Int);
    r->i = v;
    push(r);
  }
  void pushGlobal(const std::string& module, const std::string& name) {
    auto r = PickleValue::make(Kind::Global);
    r->s = module + "." + name;
    push(r);
  }
  PickleRef pop(size_t at) {
    if (stack_.empty() || (!marks_.empty() && stack_.size() <= marks_.back())) fail(at, "stack underflow");
    PickleRef v = stack_.back();
    stack_.pop_back();
    return v;
  }
  PickleRef top(size_t at) {
    if (stack_.empty()) fail(at, "stack underflow");
    return stack_.back();
  }
  std::vector<PickleRef> popToMark(size_t at) {
    if (marks_.empty()) fail(at, "no MARK on the stack");
    const size_t m = marks_.back();
    marks_.pop_back();
    std::vector<PickleRef> items(stack_.begin() + static_cast<std::ptrdiff_t>(m), stack_.end());
    stack_.resize(m);
    return items;
  }
  PickleRef memoGet(uint32_t k, size_t at) {
    const auto it = memo_.find(k);
    if (it == memo_.end()) fail(at, "memo key " + std::to_string(k) + " not set");
    return it->second;
  }
  PickleRef dictAt(const PickleRef& v, size_t at) {
    if (v->kind != Kind::Dict) fail(at, "SETITEM(S) on a non-dict");
    return v;
  }
  PickleRef listAt(const PickleRef& v, size_t at) {
    if (v->kind != Kind::List) fail(at, "APPEND(S) on a non-list");
    return v;
  }
  int64_t intArg(const PickleRef& v, size_t at, const char* what) {
    if (v->kind != Kind::Int) fail(at, std::string("tensor ") + what + " is not an int");
    return v->i;
  }
  std::vector<int64_t> intTuple(const PickleRef& v, size_t at, const char* what) {
    if (v->kind != Kind::Tuple && v->kind != Kind::List) fail(at, std::string("tensor ") + what + " is not a tuple");
    std::vector<int64_t> out;
    for (const auto& e : v->items) out.push_back(intArg(e, at, what));
    return out;
  }

  PickleRef reduce(const PickleRef& fn, const PickleRef& args, size_t at) {
    if (fn->kind != Kind::Global) fail(at, "REDUCE of a non-global callable");
    if (args->kind != Kind::Tuple) fail(at, "REDUCE arguments are not a tuple");
    const std::string& name = fn->s;
    const auto& a = args->items;
    if (name == "collections.OrderedDict" || name == "builtins.dict") {
      if (!a.empty()) fail(at, name + " with constructor arguments is not supported");
      return PickleValue::make(Kind::Dict);
    }
    if (name == "torch._utils._rebuild_tensor_v2" || name == "torch._utils._rebuild_tensor") {
      // (storage, storage_offset, size, stride, requires_grad, backward_hooks[, metadata])
      if (a.size() < 4 || a[0]->kind != Kind::Storage) fail(at, name + " with unexpected arguments");
      const int64_t offset = intArg(a[1], at, "storage offset");
      const auto size = intTuple(a[2], at, "size");
      const auto stride = intTuple(a[3], at, "stride");
      if (size.size() != stride.size())
        fail(at, "tensor size " + shapeStr(size) + " and stride " + shapeStr(stride) + " differ in rank");
      const torch::Tensor& storage = a[0]->tensor;
      int64_t last = offset, numel = 1;
      for (size_t k = 0; k < size.size(); ++k) {
        if (size[k] < 0 || stride[k] < 0) fail(at, "negative tensor size or stride");
        numel *= size[k];
        last += (size[k] - 1) * stride[k];
      }
      auto r = PickleValue::make(Kind::Tensor);
      if (numel == 0) {
        r->tensor = torch::empty(size, storage.options());
      } else {
        if (offset < 0 || last >= storage.numel())
          fail(at, "tensor of size " + shapeStr(size) + ", stride " + shapeStr(stride) + " at offset " +
                       std::to_string(offset) + " reads past its storage of " +
                       std::to_string(storage.numel()) + " elements");
        const torch::Tensor view = storage.as_strided(size, stride, offset);
        // A contiguous view of a whole storage (the usual state-dict case) shares its memory, so a
        // 2.5 GB ViT-H file is not held twice; anything else becomes an owned contiguous copy.
        r->tensor = offset == 0 && numel == storage.numel() && view.is_contiguous()
                        ? view
                        : view.clone(at::MemoryFormat::Contiguous);
      }
      return r;
    }
    if (name == "torch._utils._rebuild_parameter" || name == "torch._utils._rebuild_parameter_with_state") {
      if (a.empty() || a[0]->kind != Kind::Tensor) fail(at, name + " without a tensor");
      return a[0];
    }
    // Anything else (argparse.Namespace in training checkpoints, ...) stays an opaque object.
    auto r = PickleValue::make(Kind::Object);
    r->s = name;
    r->items = a;
    return r;
  }

  const std::string& d_;
  const PersistentLoader& pl_;
  std::string what_;
  size_t pos_ = 0;
  std::vector<PickleRef> stack_;
  std::vector<size_t> marks_;
  std::map<uint32_t, PickleRef> memo_;
};

void flatten(const PickleRef& d, const std::string& prefix, StateDict& out) {
  for (const auto& [k, v] : d->dict) {
    std::string key;
    if (k->kind == Kind::String) key = k->s;
    else if (k->kind == Kind::Int) key = std::to_string(k->i);
    else continue;
    key = prefix + key;
    if (v->kind == Kind::Tensor) out.add(key, v->tensor);
    else if (v->kind == Kind::Dict) flatten(v, key + ".", out);
    else out.ignored.push_back(key);
  }
}

}  // namespace

PickleRef PickleValue::make(Kind k) {
  auto v = std::make_shared<PickleValue>();
  v->kind = k;
  return v;
}

PickleRef PickleValue::get(const std::string& key) const {
  if (kind != Kind::Dict) return nullptr;
  for (const auto& [k, v] : dict)
    if (k->kind == Kind::String && k->s == key) return v;
  return nullptr;
}

PickleRef unpickle(const std::string& data, const PersistentLoader& persistent_load,
                   const std::string& what) {
  return Unpickler(data, persistent_load, what).run();
}

void StateDict::add(const std::string& key, const torch::Tensor& t) {
  if (!tensors.count(key)) keys.push_back(key);
  tensors[key] = t;
}

const torch::Tensor& StateDict::at(const std::string& key) const {
  const auto it = tensors.find(key);
  if (it == tensors.end()) throw std::out_of_range("state dict: no key '" + key + "'");
  return it->second;
}

PickleRef readCheckpointTree(const std::string& path) {
  const std::string what = "checkpoint '" + path + "'";
  std::unique_ptr<caffe2::serialize::PyTorchStreamReader> reader;
  try {
    reader = std::make_unique<caffe2::serialize::PyTorchStreamReader>(path);
  } catch (const std::exception& e) {
    std::string msg = e.what();
    msg = msg.substr(0, msg.find('\n'));
    throw std::runtime_error(what + ": not a readable PyTorch zip archive (" + msg + ")");
  }
  if (!reader->hasRecord("data.pkl"))
    throw std::runtime_error(what + ": no data.pkl (a TorchScript module or an old-style pickle?)");
  if (reader->hasRecord("byteorder")) {
    auto [ptr, n] = reader->getRecord("byteorder");
    const std::string order(static_cast<const char*>(ptr.get()), n);
    if (order != "little") throw std::runtime_error(what + ": byteorder '" + order + "' is not supported");
  }
  auto [pkl_ptr, pkl_size] = reader->getRecord("data.pkl");
  const std::string pkl(static_cast<const char*>(pkl_ptr.get()), pkl_size);

  std::map<std::string, torch::Tensor> storages;
  PersistentLoader load = [&](const PickleRef& pid) -> PickleRef {
    // ('storage', torch.<Type>Storage, key, location, numel)
    if (pid->kind != Kind::Tuple || pid->items.size() < 3 || pid->items[0]->kind != Kind::String ||
        pid->items[0]->s != "storage" || pid->items[1]->kind != Kind::Global ||
        pid->items[2]->kind != Kind::String)
      throw std::runtime_error(what + ": unsupported persistent id in data.pkl");
    std::string type = pid->items[1]->s;
    if (type.rfind("torch.", 0) == 0) type = type.substr(6);
    torch::ScalarType dtype;
    if (!storageDtype(type, dtype))
      throw std::runtime_error(what + ": unsupported storage type '" + pid->items[1]->s + "'");
    const std::string& key = pid->items[2]->s;
    auto it = storages.find(key);
    if (it == storages.end()) {
      const std::string rec = "data/" + key;
      if (!reader->hasRecord(rec)) throw std::runtime_error(what + ": storage record '" + rec + "' is missing");
      auto [ptr, n] = reader->getRecord(rec);
      const size_t es = c10::elementSize(dtype);
      if (n % es) throw std::runtime_error(what + ": storage '" + rec + "' size " + std::to_string(n) +
                                           " is not a multiple of " + std::to_string(es));
      torch::Tensor t = torch::empty({static_cast<int64_t>(n / es)}, torch::TensorOptions().dtype(dtype));
      if (n) std::memcpy(t.data_ptr(), ptr.get(), n);
      it = storages.emplace(key, t).first;
    }
    auto s = PickleValue::make(Kind::Storage);
    s->tensor = it->second;
    return s;
  };
  return unpickle(pkl, load, what + " data.pkl");
}

StateDict readStateDict(const std::string& path) {
  const PickleRef root = readCheckpointTree(path);
  if (root->kind != Kind::Dict)
    throw std::runtime_error("checkpoint '" + path + "': data.pkl does not hold a dict (a whole pickled module?)");
  StateDict sd;
  flatten(root, "", sd);
  return sd;
}

// ---- writing

PickleWriter& PickleWriter::proto(int version) {
  out_ += static_cast<char>(0x80);
  out_ += static_cast<char>(version);
  return *this;
}
PickleWriter& PickleWriter::op(uint8_t opcode) {
  out_ += static_cast<char>(opcode);
  return *this;
}
PickleWriter& PickleWriter::raw(const std::string& b) {
  out_ += b;
  return *this;
}
PickleWriter& PickleWriter::str(const std::string& s) {
  op('X');
  const uint32_t n = static_cast<uint32_t>(s.size());
  for (int k = 0; k < 4; ++k) out_ += static_cast<char>((n >> (8 * k)) & 0xff);
  out_ += s;
  return *this;
}
PickleWriter& PickleWriter::integer(int64_t v) {
  if (v >= 0 && v < 256) {
    op('K');
    out_ += static_cast<char>(v);
  } else if (v >= 0 && v < 65536) {
    op('M');
    out_ += static_cast<char>(v & 0xff);
    out_ += static_cast<char>((v >> 8) & 0xff);
  } else if (v >= INT32_MIN && v <= INT32_MAX) {
    op('J');
    const uint32_t u = static_cast<uint32_t>(static_cast<int32_t>(v));
    for (int k = 0; k < 4; ++k) out_ += static_cast<char>((u >> (8 * k)) & 0xff);
  } else {
    op(0x8a);
    out_ += static_cast<char>(8);
    const uint64_t u = static_cast<uint64_t>(v);
    for (int k = 0; k < 8; ++k) out_ += static_cast<char>((u >> (8 * k)) & 0xff);
  }
  return *this;
}
PickleWriter& PickleWriter::boolean(bool v) { return op(v ? op::NEWTRUE : op::NEWFALSE); }
PickleWriter& PickleWriter::none() { return op('N'); }
PickleWriter& PickleWriter::binfloat(double v) {
  op('G');
  uint64_t bits;
  std::memcpy(&bits, &v, 8);
  for (int k = 7; k >= 0; --k) out_ += static_cast<char>((bits >> (8 * k)) & 0xff);
  return *this;
}
PickleWriter& PickleWriter::global(const std::string& module, const std::string& name) {
  op('c');
  out_ += module + "\n" + name + "\n";
  return *this;
}
PickleWriter& PickleWriter::tupleOf(const std::vector<int64_t>& v) {
  if (v.empty()) return op(op::EMPTY_TUPLE);
  if (v.size() > 3) op(op::MARK);
  for (int64_t x : v) integer(x);
  if (v.size() > 3) return op(op::TUPLE);
  return op(static_cast<uint8_t>(op::TUPLE1 + v.size() - 1));
}
PickleWriter& PickleWriter::binput(uint32_t k) {
  if (k < 256) {
    op('q');
    out_ += static_cast<char>(k);
  } else {
    op('r');
    for (int b = 0; b < 4; ++b) out_ += static_cast<char>((k >> (8 * b)) & 0xff);
  }
  return *this;
}
PickleWriter& PickleWriter::binget(uint32_t k) {
  if (k < 256) {
    op('h');
    out_ += static_cast<char>(k);
  } else {
    op('j');
    for (int b = 0; b < 4; ++b) out_ += static_cast<char>((k >> (8 * b)) & 0xff);
  }
  return *this;
}
PickleWriter& PickleWriter::emptyOrderedDict() {
  global("collections", "OrderedDict");
  op(op::EMPTY_TUPLE);
  return op(op::REDUCE);
}
PickleWriter& PickleWriter::tensorRef(const std::string& storage_type, const std::string& key,
                                      int64_t numel, int64_t offset,
                                      const std::vector<int64_t>& size,
                                      const std::vector<int64_t>& stride) {
  global("torch._utils", "_rebuild_tensor_v2");
  op(op::MARK);
  op(op::MARK);  // persistent id
  str("storage");
  global("torch", storage_type);
  str(key);
  str("cpu");
  integer(numel);
  op(op::TUPLE);
  op(op::BINPERSID);
  integer(offset);
  tupleOf(size);
  tupleOf(stride);
  boolean(false);
  emptyOrderedDict();
  op(op::TUPLE);
  return op(op::REDUCE);
}

std::string storageTypeName(torch::ScalarType dtype) {
  switch (dtype) {
    case torch::kFloat32: return "FloatStorage";
    case torch::kFloat16: return "HalfStorage";
    case torch::kBFloat16: return "BFloat16Storage";
    case torch::kFloat64: return "DoubleStorage";
    case torch::kInt64: return "LongStorage";
    case torch::kInt32: return "IntStorage";
    case torch::kInt16: return "ShortStorage";
    case torch::kInt8: return "CharStorage";
    case torch::kUInt8: return "ByteStorage";
    case torch::kBool: return "BoolStorage";
    default: throw std::invalid_argument(std::string("checkpoint: unsupported dtype ") + c10::toString(dtype));
  }
}

std::string tensorBytes(const torch::Tensor& t) {
  const torch::Tensor c = t.detach().to(torch::kCPU).contiguous();
  return std::string(static_cast<const char*>(c.data_ptr()), c.numel() * c.element_size());
}

std::string writeArchiveBytes(const std::string& pickle_bytes,
                              const std::map<std::string, std::string>& storages) {
  std::string out;
  {
    caffe2::serialize::PyTorchStreamWriter w([&out](const void* p, size_t n) {
      out.append(static_cast<const char*>(p), n);
      return n;
    });
    w.writeRecord("data.pkl", pickle_bytes.data(), pickle_bytes.size());
    const std::string order = "little";
    w.writeRecord("byteorder", order.data(), order.size());
    for (const auto& [key, b] : storages) w.writeRecord("data/" + key, b.data(), b.size());
    w.writeEndOfFile();
  }
  return out;
}

void writeStateDict(const std::string& path, const StateDict& sd) {
  PickleWriter p;
  p.proto(2).emptyOrderedDict();
  constexpr size_t kBatch = 1000;  // as Python's pickler batches SETITEMS
  for (size_t b = 0; b < sd.keys.size(); b += kBatch) {
    p.op(op::MARK);
    for (size_t k = b; k < std::min(sd.keys.size(), b + kBatch); ++k) {
      const torch::Tensor& t = sd.at(sd.keys[k]);
      // Each tensor is written contiguous, in its own storage.
      std::vector<int64_t> size(t.sizes().begin(), t.sizes().end()), stride(size.size());
      int64_t st = 1;
      for (size_t d = size.size(); d-- > 0;) {
        stride[d] = st;
        st *= std::max<int64_t>(size[d], 1);
      }
      p.str(sd.keys[k]).tensorRef(storageTypeName(t.scalar_type()), std::to_string(k), t.numel(), 0,
                                  size, stride);
    }
    p.op(op::SETITEMS);
  }
  p.op(op::STOP);
  std::string out;
  {
    caffe2::serialize::PyTorchStreamWriter w([&out](const void* ptr, size_t n) {
      out.append(static_cast<const char*>(ptr), n);
      return n;
    });
    w.writeRecord("data.pkl", p.bytes().data(), p.bytes().size());
    const std::string order = "little";
    w.writeRecord("byteorder", order.data(), order.size());
    for (size_t k = 0; k < sd.keys.size(); ++k) {
      const std::string b = tensorBytes(sd.at(sd.keys[k]));
      w.writeRecord("data/" + std::to_string(k), b.data(), b.size());
    }
    w.writeEndOfFile();
  }
  writeFileAtomically(path, out);
}

}  // namespace crackscan::sam
