; A Sokoban-like grid (typed, negative preconditions, equality): the player
; walks to free cells and pushes boxes into free cells.
(define (domain sokoban-lite)
  (:requirements :strips :typing :negative-preconditions :equality)
  (:types cell direction)
  (:predicates (player ?c - cell) (box ?c - cell) (wall ?c - cell)
               (adj ?from ?to - cell ?d - direction))
  (:action move
    :parameters (?from ?to - cell ?d - direction)
    :precondition (and (player ?from) (adj ?from ?to ?d) (not (box ?to)) (not (wall ?to))
                       (not (= ?from ?to)))
    :effect (and (not (player ?from)) (player ?to)))
  (:action push
    :parameters (?from ?b ?to - cell ?d - direction)
    :precondition (and (player ?from) (adj ?from ?b ?d) (adj ?b ?to ?d) (box ?b)
                       (not (box ?to)) (not (wall ?to)))
    :effect (and (not (player ?from)) (player ?b) (not (box ?b)) (box ?to))))
