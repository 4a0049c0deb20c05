; ADL-lite: constants, `either`, a zero-parameter action, and `or`, `imply`,
; `forall`, `exists` in preconditions.
(define (domain lights)
  (:requirements :strips :typing :adl)
  (:types room - object lamp fan - device)
  (:constants hall - room)
  (:predicates (at ?r - room) (door ?a ?b - room) (in ?d - (either lamp fan) ?r - room)
               (on ?d - device) (power) (reported ?r - room))
  (:action switch-power
    :parameters ()
    :precondition (not (power))
    :effect (power))
  (:action go
    :parameters (?a ?b - room)
    :precondition (and (at ?a) (or (door ?a ?b) (door ?b ?a)))
    :effect (and (not (at ?a)) (at ?b)))
  (:action go-home
    :parameters (?r - room)
    :precondition (and (at ?r) (not (= ?r hall)))
    :effect (and (not (at ?r)) (at hall)))
  (:action turn-on
    :parameters (?d - device ?r - room)
    :precondition (and (power) (at ?r) (in ?d ?r) (not (on ?d)))
    :effect (on ?d))
  (:action report
    :parameters (?r - room)
    :precondition (and (at ?r)
                       (forall (?d - device) (imply (in ?d ?r) (on ?d)))
                       (exists (?l - lamp) (in ?l ?r)))
    :effect (reported ?r)))
