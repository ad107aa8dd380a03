# Makefile — builds the patchrelax C++ bridge (cargo, static library + generated headers), writes its pkg-config
# file, and compiles and runs the C++ test against the Rust core's reference answer.
#
#   make -C usd_plugin test                 # everything, into $(CARGO_TARGET_DIR) (default: <repo>/target)
#   make -C usd_plugin pc                   # just the library and $(BUILD)/pkgconfig/patchrelax.pc
#   PKG_CONFIG_PATH=$(make -s -C usd_plugin print-pcdir) pkg-config --cflags --libs patchrelax
#   make -C usd_plugin install PREFIX=DIR   # lib/libpatchrelax_cxx.a, include/patchrelax/, lib/pkgconfig/patchrelax.pc
#                                           # (default PREFIX /usr/local; DESTDIR is honoured for staged installs)

REPO := $(abspath $(dir $(lastword $(MAKEFILE_LIST)))..)
CARGO ?= cargo
CXX ?= g++
CARGO_TARGET_DIR ?= $(REPO)/target
PROFILE_DIR := $(abspath $(CARGO_TARGET_DIR))/release
BUILD := $(PROFILE_DIR)/usd_plugin
PC := $(BUILD)/pkgconfig/patchrelax.pc
PREFIX ?= /usr/local
ifneq ($(filter /%,$(PREFIX)),$(PREFIX))
$(error PREFIX must be an absolute path (make -C changes directory), got '$(PREFIX)')
endif
# The one version: the workspace's.
VERSION := $(shell sed -n 's/^version = "\(.*\)"$$/\1/p' $(REPO)/Cargo.toml | head -n 1)

.PHONY: lib pc test print-pcdir install
lib:
	cd $(REPO) && CARGO_TARGET_DIR=$(abspath $(CARGO_TARGET_DIR)) $(CARGO) build --release -p patchrelax-cxx --lib --example reference

pc: lib
	mkdir -p $(dir $(PC))
	sed -e 's|@PREFIX@|$(PROFILE_DIR)|' -e 's|@LIBDIR@|$(PROFILE_DIR)|' -e 's|@INCLUDEDIR@|$(REPO)/usd_plugin/include|' \
	    -e 's|@CXXBRIDGEDIR@|$(PROFILE_DIR)/cxxbridge|' -e 's|@VERSION@|$(VERSION)|' \
	    $(REPO)/usd_plugin/patchrelax.pc.in > $(PC)

# The cxx-generated headers go under include/patchrelax/cxxbridge/, not include/rust/: another cxx-based library
# in the same prefix may ship a different cxx.h.
install: lib
	install -d $(DESTDIR)$(PREFIX)/lib/pkgconfig $(DESTDIR)$(PREFIX)/include/patchrelax/cxxbridge/rust \
	    $(DESTDIR)$(PREFIX)/include/patchrelax/cxxbridge/patchrelax-cxx/src
	install -m 644 $(PROFILE_DIR)/libpatchrelax_cxx.a $(DESTDIR)$(PREFIX)/lib/
	install -m 644 $(REPO)/usd_plugin/include/patchrelax/patchrelax.h $(DESTDIR)$(PREFIX)/include/patchrelax/
	install -m 644 $(PROFILE_DIR)/cxxbridge/rust/cxx.h $(DESTDIR)$(PREFIX)/include/patchrelax/cxxbridge/rust/
	install -m 644 $(PROFILE_DIR)/cxxbridge/patchrelax-cxx/src/lib.rs.h \
	    $(DESTDIR)$(PREFIX)/include/patchrelax/cxxbridge/patchrelax-cxx/src/
	sed -e 's|@PREFIX@|$(PREFIX)|' -e 's|@LIBDIR@|$${prefix}/lib|' -e 's|@INCLUDEDIR@|$${prefix}/include|' \
	    -e 's|@CXXBRIDGEDIR@|$${includedir}/patchrelax/cxxbridge|' -e 's|@VERSION@|$(VERSION)|' \
	    $(REPO)/usd_plugin/patchrelax.pc.in > $(DESTDIR)$(PREFIX)/lib/pkgconfig/patchrelax.pc

print-pcdir:
	@echo $(dir $(PC))

$(BUILD)/relax_test: $(REPO)/usd_plugin/tests/relax_test.cpp $(REPO)/usd_plugin/include/patchrelax/patchrelax.h pc
	$(CXX) -O2 -Wall -Wextra -o $@ $< $$(PKG_CONFIG_PATH=$(dir $(PC)) pkg-config --cflags --libs patchrelax)

test: $(BUILD)/relax_test
	mkdir -p $(BUILD)/work
	$(BUILD)/relax_test $(BUILD)/work $(PROFILE_DIR)/examples/reference
	@# The comparison must be able to fail: a 1e-5 nudge of one coordinate has to be caught.
	@if $(BUILD)/relax_test --perturb $(BUILD)/work $(PROFILE_DIR)/examples/reference >$(BUILD)/work/perturb.log 2>&1; then \
	    echo "FAIL: relax_test --perturb passed; the 1e-6 check does not bite"; exit 1; \
	else echo "ok: relax_test --perturb fails as it must"; fi
