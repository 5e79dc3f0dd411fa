"""Read ELF object files and executables of any target (32/64-bit, little-endian).

One idea: the facts a cross build is checked by, read from the file itself rather than
from a host tool that may not know the target - sections (name, size, flags), symbols
(name, kind, binding, defined or not), relocations (who calls whom, for the stack
bound) and loadable segments (for the emulator).

Examples
--------
>>> e = ElfFile.read("build/x/obj/vfa_rd3_cg.o")  # doctest: +SKIP
>>> e.machine, e.section_size(".text")  # doctest: +SKIP
('aarch64', 41236)
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

__all__ = ["ElfFile", "Section", "ElfSymbol", "Segment", "ElfError"]

SHF_WRITE, SHF_ALLOC, SHF_EXECINSTR = 0x1, 0x2, 0x4
SHT_SYMTAB, SHT_RELA, SHT_REL, SHT_NOBITS = 2, 4, 9, 8
STT_OBJECT, STT_FUNC = 1, 2
_MACHINES = {3: "i386", 40: "arm", 62: "x86-64", 183: "aarch64"}


class ElfError(ValueError):
    """Not an ELF file this reader understands."""


@dataclass(frozen=True)
class Section:
    """One section header."""

    name: str
    type: int
    flags: int
    addr: int
    offset: int
    size: int
    link: int
    info: int
    entsize: int


@dataclass(frozen=True)
class ElfSymbol:
    """One symbol-table entry."""

    name: str
    value: int
    size: int
    type: int
    bind: int
    shndx: int

    @property
    def defined(self) -> bool:
        """False for an undefined (external) reference."""
        return self.shndx != 0


@dataclass(frozen=True)
class Segment:
    """One ``PT_LOAD`` program header."""

    vaddr: int
    offset: int
    filesz: int
    memsz: int
    flags: int


class ElfFile:
    """Parsed ELF file (:meth:`read`)."""

    def __init__(self, data: bytes):
        if data[:4] != b"\x7fELF":
            raise ElfError("not an ELF file")
        if data[5] != 1:
            raise ElfError("big-endian ELF is not supported")
        self.data = data
        self.is64 = data[4] == 2
        e = "<"
        if self.is64:
            (self.type, mach, _, self.entry, phoff, shoff, self.flags, _, phentsize, phnum,
             shentsize, shnum, shstrndx) = struct.unpack_from(e + "HHIQQQIHHHHHH", data, 16)
        else:
            (self.type, mach, _, self.entry, phoff, shoff, self.flags, _, phentsize, phnum,
             shentsize, shnum, shstrndx) = struct.unpack_from(e + "HHIIIIIHHHHHH", data, 16)
        self.machine = _MACHINES.get(mach, str(mach))
        self.sections: list[Section] = []
        fmt = e + ("IIQQQQIIQQ" if self.is64 else "IIIIIIIIII")
        raw = [struct.unpack_from(fmt, data, shoff + i * shentsize) for i in range(shnum)]
        strtab = raw[shstrndx] if raw else None
        for r in raw:
            name_off, typ, flags, addr, off, size, link, info, _align, entsize = r
            name = self._str(strtab[4], name_off) if strtab else ""
            self.sections.append(Section(name, typ, flags, addr, off, size, link, info,
                                         entsize))
        self.segments: list[Segment] = []
        pfmt = e + ("IIQQQQQQ" if self.is64 else "IIIIIIII")
        for i in range(phnum):
            p = struct.unpack_from(pfmt, data, phoff + i * phentsize)
            if self.is64:
                ptype, pflags, off, vaddr, _pa, filesz, memsz, _al = p
            else:
                ptype, off, vaddr, _pa, filesz, memsz, pflags, _al = p
            if ptype == 1:
                self.segments.append(Segment(vaddr, off, filesz, memsz, pflags))

    @staticmethod
    def read(path: str | Path) -> ElfFile:
        """Parse the file at ``path``."""
        return ElfFile(Path(path).read_bytes())

    def _str(self, table_off: int, off: int) -> str:
        end = self.data.index(b"\0", table_off + off)
        return self.data[table_off + off:end].decode(errors="replace")

    def section_size(self, name: str) -> int:
        """Total size of the sections called ``name`` or ``name.*``."""
        return sum(s.size for s in self.sections
                   if s.name == name or s.name.startswith(name + "."))

    def symbols(self) -> list[ElfSymbol]:
        """Entries of the static symbol table (``.symtab``)."""
        out = []
        for sec in self.sections:
            if sec.type != SHT_SYMTAB:
                continue
            strtab = self.sections[sec.link]
            fmt = "<IBBHQQ" if self.is64 else "<IIIBBH"
            n = sec.size // sec.entsize
            for i in range(1, n):
                v = struct.unpack_from(fmt, self.data, sec.offset + i * sec.entsize)
                if self.is64:
                    name, info, _o, shndx, value, size = v
                else:
                    name, value, size, info, _o, shndx = v
                out.append(ElfSymbol(self._str(strtab.offset, name), value, size, info & 0xF,
                                     info >> 4, shndx))
        return out

    def relocations(self) -> list[tuple[str, int, str]]:
        """``(section relocated, offset, symbol name)`` of every relocation."""
        syms = [None, *self.symbols()]
        out = []
        for sec in self.sections:
            if sec.type not in (SHT_RELA, SHT_REL):
                continue
            target = self.sections[sec.info].name
            if self.is64:
                fmt = "<QQq" if sec.type == SHT_RELA else "<QQ"
            else:
                fmt = "<IIi" if sec.type == SHT_RELA else "<II"
            for i in range(sec.size // sec.entsize):
                v = struct.unpack_from(fmt, self.data, sec.offset + i * sec.entsize)
                sym = v[1] >> 32 if self.is64 else v[1] >> 8
                if 0 < sym < len(syms) and syms[sym] is not None:
                    s = syms[sym]
                    name = s.name or (self.sections[s.shndx].name if s.shndx < len(
                        self.sections) else "")
                    out.append((target, v[0], name))
        return out
